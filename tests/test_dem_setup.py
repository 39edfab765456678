"""From case to deck, without running LIGGGHTS: scaling, time step, validation, injection."""

import dataclasses
import math

import pytest

from packcli.dem.render import DeckRenderError, _finalize, render
from packcli.dem.setup import build_setup, hertz_time, rayleigh_time
from packcli.errors import InputError


def test_rayleigh_time_formula():
    # LIGGGHTS docs (fix check/timestep/gran): dt_r = pi r sqrt(rho/G) / (0.1631 nu + 0.8766)
    r, rho, E, nu = 1e-4, 2500.0, 1e7, 0.25
    G = E / (2 * (1 + nu))
    assert rayleigh_time(r, rho, E, nu) == pytest.approx(math.pi * r * math.sqrt(rho / G) / (0.1631 * nu + 0.8766))


def test_hertz_time_shrinks_with_speed():
    assert hertz_time(1e-4, 2500, 1e7, 0.3, 1.0) < hertz_time(1e-4, 2500, 1e7, 0.3, 0.1)
    # Hertz: t ~ v^(-1/5)
    ratio = hertz_time(1e-4, 2500, 1e7, 0.3, 0.1) / hertz_time(1e-4, 2500, 1e7, 0.3, 3.2)
    assert ratio == pytest.approx(32 ** 0.2, rel=1e-9)


def test_timestep_is_a_fifth_of_the_rayleigh_time_of_the_smallest(dem_case):
    s = build_setup(dem_case, "1:1", "tap", resolution="quick")
    r_min = min(c.diameter_m for c in s.classes) / 2
    t_r = rayleigh_time(r_min, s.density, s.contact["youngs_modulus_pa"], s.contact["poisson_ratio"])
    assert s.dt == pytest.approx(0.2 * t_r)
    assert s.timestep["limited_by"] == "Rayleigh"
    assert s.dt < 0.1 * s.timestep["hertz_time"]


def test_hertz_limits_a_stiff_fast_case(dem_case):
    st = dataclasses.replace(dem_case.dem, tap_height_mm=100.0, timestep_fraction=0.5, hertz_fraction=0.05)
    s = build_setup(dem_case, "1:1", "tap", resolution="quick", settings=st)
    assert s.timestep["limited_by"] == "Hertz"
    assert s.dt == pytest.approx(0.05 * s.timestep["hertz_time"])


def test_mass_fractions_and_types(dem_case):
    s = build_setup(dem_case, "1:1", "tap", resolution="quick")
    assert sum(c.mass_fraction for c in s.classes) == pytest.approx(1.0)
    assert {c.atom_type for c in s.classes} == {1, 2} and s.wall_type == 3
    pure = build_setup(dem_case, "0:1", "tap", resolution="quick")
    assert [c.atom_type for c in pure.classes] == [1] and pure.n_types == 2  # types start at 1


def test_geometry_in_units_of_largest_particle(dem_case):
    s = build_setup(dem_case, "1:1", "fill", resolution="quick")
    assert s.geometry["container_diameter_m"] == pytest.approx(6.0 * s.d_max)
    assert s.d_max == pytest.approx(75e-6 * 10)  # size_scale 10


def test_contact_line_lists_only_what_is_on():
    from packcli.dem.contact import contact_line, contact_model
    from packcli.case.dem_table import DemSettings
    from packcli.effects import EFFECTS

    def line(s):
        return contact_line(contact_model(s.effects_on()))

    s = DemSettings()
    assert line(s) == "model hertz tangential history"
    assert line(EFFECTS["cohesion"].apply(s, {"cohesion_energy_density": 0.0})) == "model hertz tangential history"
    s = EFFECTS["cohesion"].apply(s, {"cohesion_energy_density": 1e4})
    s = EFFECTS["rolling_resistance"].apply(s, {"coefficient": 0.2})
    assert line(s) == "model hertz tangential history cohesion sjkr rolling_friction cdt"
    # EEPA switches the normal model and asks rolling resistance for epsd2 (edinburgh + cdt never settles)
    s = EFFECTS["adhesion_eepa"].apply(s, {"surface_energy": 1e-3})
    assert line(s) == "model edinburgh tangential history cohesion sjkr rolling_friction epsd2"


def test_render_is_deterministic_and_hashed(dem_case):
    a = render(build_setup(dem_case, "1:1", "tap", resolution="quick"), "3.8.0")
    b = render(build_setup(dem_case, "1:1", "tap", resolution="quick"), "3.8.0")
    c = render(build_setup(dem_case, "1:1", "tap", resolution="quick", seed=2), "3.8.0")
    d = render(build_setup(dem_case, "1:1", "tap", resolution="quick"), "3.9.0")
    assert a.run_id == b.run_id and a.files == b.files
    assert len({a.digest, c.digest, d.digest}) == 3
    assert ":" not in a.run_id and " " not in a.run_id


def test_repose_deck_has_meshes(dem_case):
    r = render(build_setup(dem_case, "0:1", "repose", resolution="quick"), "3.8.0")
    assert set(r.files) == {"in.deck", "meta.json", "funnel.stl", "plate.stl"}
    assert r.files["funnel.stl"].startswith(b"solid funnel")
    assert "mesh/surface file funnel.stl" in r.files["in.deck"].decode()


def test_too_many_particles_is_refused_before_rendering(dem_case):
    st = dataclasses.replace(dem_case.dem, max_particles=50)
    with pytest.raises(InputError, match="dem.max_particles"):
        build_setup(dem_case, "1:1", "tap", resolution="quick", settings=st)


@pytest.mark.parametrize("value", ["1\nshell rm -rf /", "x; shell ls", 'a"b', "$(v_x)", float("nan"), True, None])
def test_only_numbers_and_tokens_reach_a_deck(value):
    with pytest.raises(DeckRenderError):
        _finalize(value)


def test_tokens_and_numbers_pass():
    assert _finalize(0.1) == "0.1" and _finalize(3) == "3"
    assert _finalize("model hertz tangential history") == "model hertz tangential history"


@pytest.mark.parametrize("field, value, msg", [
    ("youngs_modulus_pa", "5e6", "must be a number"),
    ("youngs_modulus_pa", 1.0, "must be >= 10000"),
    ("restitution", 1.5, "must be <= 0.99"),
    ("friction", float("inf"), "must be finite"),
])
def test_bad_dem_contact_values(tmp_path, field, value, msg):
    from conftest import DEM_CASE
    from packcli.case.loader import load_case

    text = (DEM_CASE / "case.toml").read_text()
    v = f'"{value}"' if isinstance(value, str) else ("inf" if value == float("inf") else repr(value))
    text = text.replace("[dem.contact]\n", f"[dem.contact]\n{field} = {v}\n", 1)
    text = "\n".join(l for l in text.splitlines() if not (l.startswith(field + " =") and v not in l))
    (tmp_path / "case.toml").write_text(text)
    (tmp_path / "measurements.csv").write_text((DEM_CASE / "measurements.csv").read_text())
    with pytest.raises(InputError, match=msg) as e:
        load_case(tmp_path)
    assert f"dem.contact.{field}" in str(e.value)


def test_every_random_seed_of_a_deck_is_a_distinct_prime(dem_case):
    # measured: a particle template and the distribution on the same prime abort LIGGGHTS
    import re

    for seed in (1, 2, 10, 100, 5000):
        deck = render(build_setup(dem_case, "1:1", "tap", resolution="quick", seed=seed), "x").files["in.deck"].decode()
        seeds = [int(m) for m in re.findall(r"particletemplate/sphere (\d+)", deck)]
        seeds += [int(re.search(r"massbased (\d+)", deck).group(1)), int(re.search(r"insert/pack seed (\d+)", deck).group(1))]
        assert len(set(seeds)) == len(seeds)
        assert all(s > 10000 and all(s % d for d in range(2, int(s**0.5) + 1)) for s in seeds)


def test_a_heap_is_at_rest_at_ten_times_a_beds_gate(dem_case):
    # a heap sheds single particles over the plate's rim, each in flight above a bed's gate
    # (the test case sets its heaps' gate itself: here without it)
    plain = dataclasses.replace(dem_case.dem, repose={k: v for k, v in dem_case.dem.repose.items()
                                                      if k != "settle_ke_ratio"})
    bed = build_setup(dem_case, "1:1", "tap", resolution="quick", settings=plain)
    heap = build_setup(dem_case, "1:1", "repose", resolution="quick", settings=plain)
    assert heap.settle_ke_ratio == pytest.approx(10 * bed.settle_ke_ratio)
    assert build_setup(dem_case, "1:1", "repose", resolution="quick").settle_ke_ratio == 1e-5  # its own
    own = dataclasses.replace(dem_case.dem, repose={**dem_case.dem.repose, "settle_ke_ratio": 3e-6})
    assert build_setup(dem_case, "1:1", "repose", resolution="quick", settings=own).settle_ke_ratio == 3e-6
    deck = render(heap, "3.8.0").files["in.deck"].decode()  # the gate as rendered
    gate = heap.settle_ke_ratio * heap.mean_particle_mass * 9.81 * heap.mean_diameter
    assert f"variable ke_gate equal {gate:.10g}*atoms" in deck
