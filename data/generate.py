"""Regenerate the shipped example missions (deterministic: fixed seeds). Run from the repo root:
python data/generate.py. The files it writes are committed; this script documents them."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from tourplan.geography import GeoFrame

HERE = Path(__file__).parent


def write(path: Path, header: list[str], rows: list[list[object]], comment: str) -> None:
    with path.open("w", newline="", encoding="utf-8") as handle:
        handle.write(f"# {comment}\n")
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(rows)


def fmt(value: float) -> str:
    return f"{value:.2f}"


def auv_mines() -> None:
    """The paper's motivating scenario: a surface ship has located suspected mines; two AUVs
    must look at each closely enough to classify it. Some contacts are fouled by growth
    (low k, uncertain), some positions are only known to a few metres."""
    rng = np.random.default_rng(7)
    rows = []
    for i in range(14):
        x, y = rng.uniform(100, 1900), rng.uniform(-600, 600)
        k = float(rng.choice([12.0, 20.0, 30.0, 45.0]))
        uncertain = i % 3 == 0
        row = [f"M{i + 1:02d}", fmt(x), fmt(y), fmt(k)]
        if i % 2:  # requirement as information, nats
            row += [fmt(rng.uniform(2.0, 8.0)), "", ""]
        else:  # requirement as a variance reduction
            row += ["", "1.00", fmt(rng.choice([0.2, 0.1]))]
        row += [fmt(5.0) if uncertain else "", fmt(0.2 * k) if uncertain else "",
                "40" if i == 3 else ""]
        rows.append(row)
    write(HERE / "auv_mines" / "targets.csv",
          ["id", "x", "y", "k", "info", "p0", "p_final", "sigma_pos", "sigma_k", "q_k"], rows,
          "Suspected mines located by a surface ship (metres); k in metres; info in nats")
    write(HERE / "auv_mines" / "vehicles.csv",
          ["id", "x", "y", "speed", "bandwidth", "heading", "turn_radius", "end_x", "end_y"],
          [["AUV1", "0", "-50", "2.0", "1.0", "0", "", "", ""],
           ["AUV2", "0", "50", "1.5", "1.0", "", "8", "0", "50"]],
          "Two AUVs launched from the ship; AUV2 turns on an 8 m radius and returns")


# Where the geographic AUV mission's ship lies: the North Sea off Zeebrugge, Belgium, about
# 10 km from the beach, in water where First and Second World War mines are still found.
AUV_SHIP = (51.40, 3.05)


def auv_mines_geo() -> None:
    """The AUV mission placed on the Earth: its x, y (metres east and north of the ship) as
    WGS84 lat, lon to 1e-7 degrees (about 1 cm)."""
    frame = GeoFrame(*AUV_SHIP)
    columns = {"x": "lon", "y": "lat", "end_x": "end_lon", "end_y": "end_lat",
               "true_x": "true_lon", "true_y": "true_lat"}
    for name in ("targets", "vehicles"):
        lines = (HERE / "auv_mines" / f"{name}.csv").read_text(encoding="utf-8").splitlines()
        table = list(csv.reader(line for line in lines if not line.startswith("#")))
        header, rows = table[0], table[1:]
        for x_name, y_name in (("x", "y"), ("end_x", "end_y"), ("true_x", "true_y")):
            if x_name not in header:
                continue
            i, j = header.index(x_name), header.index(y_name)
            for row in rows:
                if row[i]:
                    lon, lat = frame.to_lonlat([float(row[i]), float(row[j])])[0]
                    row[i], row[j] = f"{lat:.7f}", f"{lon:.7f}"
            header[i], header[j] = columns[y_name], columns[x_name]
        comment = lines[0].removeprefix("# ").replace(" (metres)", "")
        write(HERE / "auv_mines_geo" / f"{name}.csv", header, rows,
              f"{comment}; WGS84 lat, lon off Zeebrugge (North Sea), ship at "
              f"{AUV_SHIP[0]} N {AUV_SHIP[1]} E")


def clustered() -> None:
    """Three tight groups of well-visible targets (their disks overlap into clusters) and a
    few isolated, poorly visible ones."""
    rng = np.random.default_rng(11)
    rows = []
    centres = [(300, 300), (900, -200), (1400, 500)]
    for c, (cx, cy) in enumerate(centres):
        for j in range(6):
            rows.append([f"C{c + 1}-{j + 1}", fmt(cx + rng.normal(0, 40)),
                         fmt(cy + rng.normal(0, 40)), "30", "1.0"])
    for j in range(5):
        rows.append([f"I{j + 1}", fmt(rng.uniform(0, 1600)), fmt(rng.uniform(-600, 800)), "5",
                     "2.0"])
    write(HERE / "clustered" / "targets.csv", ["id", "x", "y", "k", "info"], rows,
          "Three clusters of visible targets and five isolated, poorly visible ones")
    write(HERE / "clustered" / "vehicles.csv", ["id", "x", "y", "speed", "bandwidth"],
          [["V1", "0", "0", "5", "1"], ["V2", "0", "100", "5", "1"], ["V3", "0", "-100", "4", "2"]],
          "Three survey drones")


def large() -> None:
    """Five hundred targets over a 10 km square, eight vehicles from two launch points."""
    rng = np.random.default_rng(23)
    rows = [[f"T{i:04d}", fmt(rng.uniform(0, 10000)), fmt(rng.uniform(0, 10000)),
             fmt(rng.uniform(5, 40)), fmt(rng.uniform(0.5, 5.0))] for i in range(500)]
    write(HERE / "large" / "targets.csv", ["id", "x", "y", "k", "info"], rows,
          "500 random targets over 10 km x 10 km")
    write(HERE / "large" / "vehicles.csv", ["id", "x", "y", "speed", "bandwidth"],
          [[f"U{i + 1}", "0" if i < 4 else "10000", "0", "10", "1"] for i in range(8)],
          "Eight drones from two corners")


if __name__ == "__main__":
    auv_mines()
    auv_mines_geo()
    clustered()
    large()
