"""Packing fractions on configurations with known answers."""

import itertools
import math

import numpy as np
import pytest

from packcli.analysis.packing import (Container, bulk_packing_fraction, core_packing_fraction, volume_in_window,
                                      _rect_area, _lens_area)


def _sc(n):
    g = np.arange(n) + 0.5
    X, Y, Z = np.meshgrid(g, g, g, indexing="ij")
    return X.ravel(), Y.ravel(), Z.ravel(), np.full(n**3, 0.5)


def _fcc(n, a=1.0):
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    pts = np.array([np.array(c) + b for c in itertools.product(range(n), repeat=3) for b in basis]) * a
    return pts[:, 0], pts[:, 1], pts[:, 2], np.full(len(pts), a / (2 * math.sqrt(2)))


def test_simple_cubic_bulk_and_core():
    x, y, z, r = _sc(10)
    box = Container("box", xlo=0, xhi=10, ylo=0, yhi=10)
    bulk = bulk_packing_fraction(x, y, z, r, box)
    assert bulk["pf_total"] == pytest.approx(math.pi / 6, abs=1e-3)
    assert bulk["pf"] == pytest.approx(math.pi / 6, abs=1e-3)  # trimmed at a lattice plane: still exact
    assert core_packing_fraction(x, y, z, r, box)["pf"] == pytest.approx(math.pi / 6, abs=1e-3)


def test_fcc_core_window_cut_through_spheres():
    # margin 2*sqrt(2) diameters = 2 lattice constants: the window [2, 10] cuts through many spheres
    x, y, z, r = _fcc(12)
    box = Container("box", xlo=0, xhi=12, ylo=0, yhi=12)
    res = core_packing_fraction(x, y, z, r, box, margin_diameters=2 * math.sqrt(2), bed_height=12.0)
    assert res["pf"] == pytest.approx(math.pi / (3 * math.sqrt(2)), abs=1e-3)  # 0.7405


def test_partial_sphere_volumes_match_monte_carlo():
    rng = np.random.default_rng(5)
    n = 300
    x, y = rng.uniform(-1.2, 1.2, n), rng.uniform(-1.2, 1.2, n)
    z, r = rng.uniform(-0.2, 1.2, n), rng.uniform(0.05, 0.25, n)
    for window in (Container("cylinder", radius=0.8), Container("box", xlo=-0.7, xhi=0.5, ylo=-0.6, yhi=0.9)):
        exact = volume_in_window(x, y, z, r, window, 0.1, 0.9).sum()
        # Monte Carlo: solid fraction of the window (spheres may overlap; volumes add)
        m = 400_000
        if window.kind == "cylinder":
            rr, t = 0.8 * np.sqrt(rng.random(m)), rng.uniform(0, 2 * np.pi, m)
            px, py = rr * np.cos(t), rr * np.sin(t)
        else:
            px, py = rng.uniform(-0.7, 0.5, m), rng.uniform(-0.6, 0.9, m)
        pz = rng.uniform(0.1, 0.9, m)
        count = np.zeros(m)
        for xi, yi, zi, ri in zip(x, y, z, r):
            count += (px - xi) ** 2 + (py - yi) ** 2 + (pz - zi) ** 2 <= ri * ri
        wv = window.area * 0.8
        mc = count.mean() * wv
        assert exact == pytest.approx(mc, rel=0.02)


def test_slice_areas_exact_limits():
    assert _lens_area(np.array([0.3]), 1.0, np.array([0.2]))[0] == pytest.approx(math.pi * 0.09)
    assert _lens_area(np.array([2.0]), 1.0, np.array([0.5]))[0] == pytest.approx(math.pi)
    assert _lens_area(np.array([0.3]), 1.0, np.array([1.4]))[0] == 0.0
    # half a disk cut by one side of a large rectangle; a quarter at a corner
    assert _rect_area(1.0, 0.0, 0.0, 0.0, 10, -10, 10) == pytest.approx(math.pi / 2)
    assert _rect_area(1.0, 0.0, 0.0, 0.0, 10, 0.0, 10) == pytest.approx(math.pi / 4)


def test_sphere_cut_by_plane_is_a_cap():
    # a unit sphere centred at z = 0 cut at z = 0.5: cap volume pi h^2 (3R - h)/3 with h = 0.5 outside
    window = Container("box", xlo=-5, xhi=5, ylo=-5, yhi=5)
    v = volume_in_window([0.0], [0.0], [0.0], [1.0], window, -5.0, 0.5)[0]
    cap = math.pi * 0.5**2 * (3 - 0.5) / 3
    assert v == pytest.approx(4 / 3 * math.pi - cap, rel=1e-6)


def test_core_needs_room():
    x, y, z, r = _sc(4)
    res = core_packing_fraction(x, y, z, r, Container("box", xlo=0, xhi=4, ylo=0, yhi=4))
    assert math.isnan(res["pf"]) and "too small" in res["note"]


def test_periodic_cell_counts_spheres_across_its_sides_whole():
    # a simple-cubic lattice shifted by half a spacing: every sphere at the cell's sides is cut in
    # two by them, and the periodic image supplies the other half
    x, y, z, r = _sc(10)
    x, y = (x + 0.5) % 10 - 0.0, (y + 0.5) % 10
    cell = Container("periodic", xlo=0, xhi=10, ylo=0, yhi=10)
    assert bulk_packing_fraction(x, y, z, r, cell)["pf"] == pytest.approx(math.pi / 6, abs=1e-3)
    assert core_packing_fraction(x, y, z, r, cell)["pf"] == pytest.approx(math.pi / 6, abs=1e-3)
    # the same spheres seen as a walled box lose the halves outside it
    box = Container("box", xlo=0, xhi=10, ylo=0, yhi=10)
    assert core_packing_fraction(x, y, z, r, box)["pf"] == pytest.approx(math.pi / 6, abs=1e-3)
    assert volume_in_window(x, y, z, r, box, 0, 10).sum() < volume_in_window(x, y, z, r, cell, 0, 10).sum()


def test_quadrant_shares_split_each_sphere_by_volume():
    from packcli.analysis.packing import Container, quadrant_shares

    box = Container("box", xlo=0.0, xhi=4.0, ylo=0.0, yhi=4.0)
    x = np.array([0.5, 2.0, 2.0, 3.5])
    y = np.array([0.5, 3.0, 2.0, 3.5])
    s = quadrant_shares(x, y, np.full(4, 0.4), box)
    assert s.sum(axis=1) == pytest.approx(np.ones(4))
    assert s[0].tolist() == [1.0, 0.0, 0.0, 0.0] and s[3].tolist() == [0.0, 0.0, 0.0, 1.0]
    assert s[1] == pytest.approx([0.0, 0.5, 0.0, 0.5])  # centred on the x plane: half each side
    assert s[2] == pytest.approx([0.25] * 4)  # on the centre point
    # a plane at 0.2 r from the centre leaves (r - s)^2 (2r + s) / 4r^3 beyond it (the cap volume)
    off = quadrant_shares(np.array([2.08]), np.array([3.0]), np.array([0.4]), box)[0]
    assert off[1] == pytest.approx(0.8**2 * 2.2 / 4)
    # in a periodic cell the part of a sphere across a side counts where it wraps to
    cell = Container("periodic", xlo=0.0, xhi=4.0, ylo=0.0, yhi=4.0)
    w = quadrant_shares(np.array([0.0]), np.array([1.0]), np.array([0.4]), cell)[0]
    assert w == pytest.approx([0.5, 0.0, 0.5, 0.0])
