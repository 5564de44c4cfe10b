"""Visibility disks and clusters: pass radii, overlap components, poorly visible targets."""

from __future__ import annotations

import numpy as np
import pytest

from tourplan import Mission, Sensor, Target, Vehicle
from tourplan.geometry import disk_polygons, pass_radii, visibility_disks
from tourplan.geometry.disks import _overlap_components


def test_pass_radius_is_where_an_infinite_pass_collects_the_requirement():
    """low-snr: d = (pi w k^4 / (2 V I))^(1/3) for the fleet's smallest w/V."""
    mission = Mission((Target("a", 0, 0, k=2.0, info=3.0),),
                      (Vehicle("fast", 0, 9, speed=4.0, bandwidth=1.0),
                       Vehicle("slow", 0, 9, speed=1.0, bandwidth=1.0)), Sensor.LOW_SNR)
    expected = (np.pi * 0.25 * 2.0**4 / (2 * 3.0)) ** (1 / 3)
    assert pass_radii(mission)[0] == pytest.approx(expected, rel=1e-9)


def test_clusters_match_a_brute_force_overlap_graph():
    """Cluster numbers equal the components of the all-pairs overlap graph, also across the
    chunks the KD-tree search works in."""
    from scipy.sparse.csgraph import connected_components

    rng = np.random.default_rng(4)
    centres = rng.uniform(0, 100, (300, 2))
    radii = rng.uniform(0.5, 4.0, 300)
    gaps = np.hypot(*(centres[:, None] - centres[None]).transpose(2, 0, 1))
    _, want = connected_components(gaps <= radii[:, None] + radii[None, :], directed=False)
    got = _overlap_components(centres, radii, chunk=37)
    # Same partition: a bijection between labels.
    pairs = set(zip(got.tolist(), want.tolist(), strict=True))
    assert len(pairs) == len(set(got.tolist())) == len(set(want.tolist()))
    assert got[0] == 0 and all(got[i] <= max(got[:i], default=-1) + 1 for i in range(300))


def test_isolated_small_disks_are_poorly_visible():
    """Far-apart targets with tiny disks are isolated and poorly visible; touching ones not."""
    targets = (Target("a", 0, 0, k=0.1, info=1.0), Target("b", 100, 0, k=0.1, info=1.0),
               Target("c", 100, 0.01, k=0.1, info=1.0))
    disks = visibility_disks(Mission(targets, (Vehicle("v", 0, 0, 1.0, 1.0),)))
    assert disks.clusters == (0, 1, 1)
    assert disks.isolated.tolist() == [True, False, False]
    assert disks.poorly_visible.tolist() == [True, False, False]


def test_disk_polygons_are_closed_rings_and_none_for_zero_radius():
    """Each ring closes on itself and lies on its circle; a zero radius has no polygon."""
    rings = disk_polygons(np.array([[1.0, 2.0], [0.0, 0.0]]), np.array([3.0, 0.0]))
    ring = np.array(rings[0])
    assert rings[1] is None and np.array_equal(ring[0], ring[-1])
    assert np.hypot(ring[:, 0] - 1.0, ring[:, 1] - 2.0) == pytest.approx(3.0)
