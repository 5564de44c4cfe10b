"""plan.html in a real headless browser (Debian's Chromium driven by Playwright): it loads
from file:// with no network request and no console error, the slider moves the vehicles to
where their paths put them, a target's hover tells its numbers, and the page is not blank."""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np
import pytest

from tourplan import Mission, Target, Vehicle
from tourplan.app.cli import main
from tourplan.geography import GeoFrame
from tourplan.io import write_plan
from tourplan.io.report import SLIDER_STEPS, report_html, vehicle_positions
from tourplan.planner import plan
from tourplan.tours import Tour, make_plan

CHROMIUM = Path("/usr/bin/chromium")
# Without the background-networking flags Chromium dials out at start, which a closed network
# (and this test) refuses.
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync"]
needs_chromium = pytest.mark.skipif(not CHROMIUM.exists(),
                                    reason="needs Debian's chromium at /usr/bin/chromium "
                                    "(apt-get install chromium; .ci/run installs it)")
# A generous cap on each wait for the page (a busy machine), never a sleep.
WAIT_MS = 120_000


@pytest.fixture(scope="module")
def geo_plan():
    """Two vehicles (one with a turn radius, one that must come home) off Brest."""
    mission = Mission((Target("a", 30.0, 5.0, k=3.0, info=1.0),
                       Target("b", 60.0, -10.0, k=2.0, info=0.5),
                       Target("c", 20.0, 40.0, k=2.5, info=0.8)),
                      (Vehicle("v", 0.0, 0.0, speed=2.0, bandwidth=1.0, turn_radius=2.0),
                       Vehicle("w", 0.0, 10.0, speed=1.0, bandwidth=1.0, end=(0.0, 10.0))),
                      name="off Brest", frame=GeoFrame(48.35, -4.55))
    return plan(mission, time_limit=1.0, iterations=10)


def test_vehicle_positions_follow_the_path_at_speed(geo_plan):
    """At t = length so far / speed a vehicle is on its path's vertex; after its end it
    stays there."""
    tour = geo_plan.tours[0]
    speed = geo_plan.mission.vehicles[0].speed
    steps = np.hypot(*np.diff(tour.points, axis=0).T)
    clock = np.concatenate([[0.0], np.cumsum(steps)]) / speed
    where = vehicle_positions(geo_plan, np.r_[clock, clock[-1] + 100.0])[tour.vehicle_id]
    assert np.allclose(where[:-1], tour.points, atol=1e-9)
    assert np.allclose(where[-1], tour.points[-1])


def test_report_is_one_self_contained_page(geo_plan, tmp_path):
    """write_plan(formats=[..., "html"]) writes plan.html: plotly.js inline, no external
    script or style, latitudes and longitudes in the hover of a geolocated mission."""
    write_plan(geo_plan, tmp_path / "out", formats=["json", "html"])
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["plan.html", "plan.json"]
    page = (tmp_path / "out" / "plan.html").read_text(encoding="utf-8")
    assert not re.search(r"<script[^>]+src=|<link[^>]+href=", page)
    assert "Plotly.newPlot" in page and len(page) > 1_000_000  # the bundled plotly.js
    assert "Plotly.animate(" not in page  # no auto-play: the vehicles wait at their starts
    lonlat = geo_plan.mission.frame.to_lonlat(geo_plan.mission.positions)
    assert f"lat {lonlat[0, 1]:.7f}" in page and f"lon {lonlat[0, 0]:.7f}" in page
    assert "off Brest" in page
    assert "<td>routing.solver</td>" in page and "<td>lower_bound_s</td>" in page  # solver
    assert "<td>in visiting order</td>" not in page and "<th>in visiting order</th>" in page


def test_report_escapes_what_the_input_names():
    """Names with markup (mission, vehicle, target) are shown as text, never run or drawn as
    HTML, in the page or in plotly's labels."""
    mission = Mission((Target("<b>t</b>", 5.0, 1.0, k=2.0, info=1.0),),
                      (Vehicle("</script><i>v", 0.0, 0.0, speed=1.0, bandwidth=1.0),),
                      name="<script>alert(1)</script>")
    page = report_html(make_plan(mission, [Tour("</script><i>v", [[0, 0], [10, 0]])]))
    assert "alert(1)</script>" not in page and "<i>v" not in page and "<b>t</b>" not in page
    assert "path of &lt;" in page  # the legend's name, escaped for plotly's pseudo-HTML
    assert "target &lt;b&gt;t&lt;" in page  # its hover


def test_report_marks_a_plan_that_does_not_verify():
    """A user's (or an unverified baseline's) paths that leave a target short: the page says
    so above the map and draws that target apart; a vehicle with no path waits at its
    start."""
    mission = Mission((Target("near", 5.0, 0.0, k=2.0, info=1.0),
                       Target("far", 500.0, 0.0, k=2.0, info=1.0)),
                      (Vehicle("v", 0.0, 0.0, speed=1.0, bandwidth=1.0),
                       Vehicle("idle", 0.0, 5.0, speed=1.0, bandwidth=1.0)))
    short = make_plan(mission, [Tour("v", [[0.0, 0.0], [10.0, 0.0]], ("near",))])
    assert not short.ok
    page = report_html(short)
    assert "This plan does NOT verify: 1 target(s) short" in page
    assert '"targets NOT satisfied"' in page  # the short target's own trace
    assert np.allclose(vehicle_positions(short, np.array([0.0, 5.0]))["idle"], [[0, 5], [0, 5]])


def test_cli_report_flag(tmp_path):
    """`plan --report` adds plan.html to the usual files."""
    (tmp_path / "targets.csv").write_text("id,x,y,k,info\na,30,5,3,1\n", encoding="utf-8")
    (tmp_path / "vehicles.csv").write_text("id,x,y,speed,bandwidth\nv,0,0,2,1\n",
                                           encoding="utf-8")
    out = tmp_path / "out"
    code = main(["plan", str(tmp_path / "targets.csv"), "--vehicles",
                 str(tmp_path / "vehicles.csv"), "--out", str(out), "--iterations", "5",
                 "--no-picture", "--report", "--quiet"])
    assert code == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "plan.geojson", "plan.html", "plan.json", "waypoints.csv"]
    assert (out / "plan.html").read_text(encoding="utf-8").startswith("<!DOCTYPE html>")


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield chromium
        chromium.close()


@pytest.fixture(scope="module")
def report_page(geo_plan, browser, tmp_path_factory):
    """The report loaded from file://, with every request and console message recorded."""
    path = tmp_path_factory.mktemp("report") / "out"
    write_plan(geo_plan, path, formats=["html"])
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    requests: list[str] = []
    messages: list[str] = []
    page.on("request", lambda request: requests.append(request.url))
    page.on("console", lambda message: messages.append(f"{message.type}: {message.text}"))
    page.on("pageerror", lambda error: messages.append(f"pageerror: {error}"))
    url = (path / "plan.html").as_uri()
    page.goto(url)
    page.wait_for_function("() => document.getElementById('map')?._fullLayout?.sliders",
                           timeout=WAIT_MS)
    yield page, url, requests, messages
    page.close()


@needs_chromium
def test_page_loads_offline_without_errors(report_page):
    page, url, requests, messages = report_page
    assert requests == [url]
    assert [m for m in messages if m.startswith(("error", "pageerror"))] == []


def _vehicle_trace(page) -> dict:
    """The moving markers' trace as the graph div draws it (plotly's decoded full data):
    index, ids, x, y."""
    return page.evaluate("""() => {
        const data = document.getElementById('map')._fullData;
        const i = data.findIndex(t => t.name === "vehicles at the slider's time");
        return {index: i, ids: Array.from(data[i].text), x: Array.from(data[i].x),
                y: Array.from(data[i].y)};
    }""")


@needs_chromium
def test_slider_moves_the_vehicles_along_their_paths(report_page, geo_plan):
    """A click on the slider's rail moves every vehicle marker to where its path puts it at
    the step's time."""
    page = report_page[0]
    before = _vehicle_trace(page)
    assert before["index"] >= 0
    assert page.evaluate("() => document.getElementById('map')._fullLayout.sliders[0].active") == 0
    starts = {v.id: v.start for v in geo_plan.mission.vehicles}  # no play until asked
    for vid, x, y in zip(before["ids"], before["x"], before["y"], strict=True):
        assert np.allclose([x, y], starts[vid])
    rail = page.locator(".slider-rail-rect").bounding_box()
    page.mouse.click(rail["x"] + 0.6 * rail["width"], rail["y"] + rail["height"] / 2)
    page.wait_for_function("""(x0) => {
        const gd = document.getElementById('map');
        const t = gd._fullData.find(t => t.name === "vehicles at the slider's time");
        return gd._fullLayout.sliders[0].active > 0 && t.x[0] !== x0;
    }""", arg=before["x"][0], timeout=WAIT_MS)
    step = page.evaluate("() => document.getElementById('map')._fullLayout.sliders[0].active")
    after = _vehicle_trace(page)
    assert 0 < step < SLIDER_STEPS - 1
    time = step * geo_plan.mission_time / (SLIDER_STEPS - 1)
    expected = vehicle_positions(geo_plan, np.array([time]))
    for vid, x, y in zip(after["ids"], after["x"], after["y"], strict=True):
        assert np.allclose([x, y], expected[vid][0], atol=1e-6)
    assert not np.allclose(before["x"], after["x"])


@needs_chromium
def test_target_hover_tells_requirement_collection_and_server(report_page, geo_plan):
    """Hovering a target's marker shows its required and collected nats, margin and who
    served it, with its latitude and longitude."""
    page = report_page[0]
    target = geo_plan.mission.targets[0]
    point = page.evaluate("""([x, y]) => {
        const gd = document.getElementById('map'), layout = gd._fullLayout;
        const box = gd.querySelector('.nsewdrag').getBoundingClientRect();
        return [box.left + layout.xaxis.l2p(x), box.top + layout.yaxis.l2p(y)];
    }""", [target.x, target.y])
    page.mouse.move(*point)
    page.wait_for_selector(".hoverlayer .hovertext", timeout=WAIT_MS)
    text = page.text_content(".hoverlayer")
    result = geo_plan.verification
    assert f"target {target.id}" in text
    assert f"required {result.required[0]:.6g} nats" in text
    assert f"collected {result.collected[0]:.6g} nats" in text
    assert "margin" in text and "served by" in text and "lat " in text


@needs_chromium
def test_screenshot_is_not_blank(report_page, tmp_path):
    """The rendered page has many colours, among them each vehicle's path colour."""
    import matplotlib.image

    page = report_page[0]
    picture = page.screenshot(full_page=True)
    (tmp_path / "report.png").write_bytes(picture)
    pixels = (matplotlib.image.imread(io.BytesIO(picture))[..., :3] * 255).round()
    colours = {tuple(p) for p in pixels.reshape(-1, 3).astype(int)}
    assert len(colours) > 200
    for hex_colour in ("#1f77b4", "#ff7f0e"):  # the first two vehicles' paths (plotly D3)
        rgb = tuple(int(hex_colour[i:i + 2], 16) for i in (1, 3, 5))
        assert rgb in colours
