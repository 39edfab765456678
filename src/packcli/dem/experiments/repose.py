"""The repose funnel: the paper's fixed-funnel method (section 2.2: orifice 2.5 mm, cone angle
30 deg, tip 25 mm above the plate), scaled to DEM in units of the case's apparatus length (its largest D50: one funnel and one
plate for every mixture of a case).

* The funnel is a conical frustum, open at both ends, and the plate a disk of finite diameter;
  both are written as binary STL with numpy-stl and loaded by ``fix mesh/surface``.
* The case's cone angle is taken as the half-angle between the funnel wall and its axis (the
  paper does not say; 30 deg from the axis makes the wall 60 deg from horizontal, steeper than
  either powder's repose angle, so the funnel can empty).
* The real orifice is 33-130 particle diameters wide and the heap tens of thousands of particles:
  too many for two cores. The DEM keeps the shape (cone angle) and scales the sizes: orifice,
  plate and tip height are numbers of the case's largest diameter (``[dem.repose]``), printed with
  every run. Powder is poured into the funnel from above; what falls past the plate's edge leaves the
  box and is removed (``thermo_modify lost ignore``), as the excess falls off the real plate.
* A cohesive powder can arch over the orifice: then the fraction that passed is recorded and the
  run ends as ``no_flow`` instead of giving an angle.
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np

from ...analysis.checks import FLOW_COEFFICIENT_RANGE, REPOSE_RANGE, check_inside, check_population, check_value
from ...analysis.discharge import BEVERLOO_C, BEVERLOO_K, ONE_RUN_RELATIVE_SD, flow_coefficient, funnel_discharge
from ...analysis.repose import angle_of_repose
from ...constants import GRAVITY
from ...errors import CalculationFailed, ReadError
from ...io.liggghts_dump import inserted_count, printed_lines
from .base import (
    Experiment,
    Layout,
    read_frames,
    rendered_radii,
)

DEFAULTS = {"orifice_diameters": 8.0, "plate_diameters": 24.0, "tip_height_diameters": 10.0,
            "funnel_height_diameters": 10.0}
# A heap's settle gate is HEAP_KE_FACTOR x a bed's ([dem.repose] settle_ke_ratio sets it): a heap
# keeps shedding single particles over the plate's rim, each of them in flight carrying more than a
# bed's gate. Measured on the paper case's S heap (quick, 33,440 poured, 13,600 on the plate): for
# its last 120 chunks the KE ratio hovered at 3e-5 - 3e-4 while 30 particles (0.2 %) left, and the
# time cap ended it unsettled with its angle fixed (22.6 +- 0.6 deg from the last dump).
HEAP_KE_FACTOR = 10.0
# The plate is the fixed-funnel method's base. A case may make it a surface of its own
# ([dem.repose] plate_friction, plate_rolling_friction): rough, so that it holds the heap's bottom
# layer (with the walls' friction 0.5, heaps of 0.5 mm and 1 mm spheres did not hold at all; a
# base of friction 0.9 and rolling friction 0.9 held them, issue #12). Then effects leave it alone
# unless they name a plate value. Without those keys the plate is part of the walls, as before:
# the loop's twin tests on the small case flip between cohesion and rolling resistance when the
# rolling probe stops moving the plate (measured; issue #14 makes diagnose noise-aware first).
# Rolling friction reaches the plate only where a rolling term is on (an effect switches it on).
PLATE_KEYS = {"plate_friction": "coefficientFriction", "plate_rolling_friction": "coefficientRollingFriction"}
HEAP_ANGLE_GUESS = 45.0  # deg: only to size how much powder to pour (excess falls off)
POUR_EXCESS = 1.4
NO_FLOW_FRACTION = 0.5  # less than this passing the orifice = the funnel arched over


class NoFlow(CalculationFailed):
    """The powder arched over the orifice: a physical outcome, recorded, not a number."""

    failure = "no_flow"

    def __init__(self, message, result):
        super().__init__(message)
        self.result = result


class NoHeap(NoFlow):
    """The powder ran off the plate: no heap to measure (an outcome too)."""

    failure = "no_heap"


class HeapAtFunnel(NoFlow):
    """The heap grew up to the funnel's tip: the tip, not the powder, ended its growth, so its
    angle is the apparatus' (an outcome; a taller tip measures it)."""

    failure = "heap_at_funnel"


REPOSE_GEOMETRY = (("tip_z_m", 1e-9, 1e3), ("plate_radius_m", 1e-9, 100), ("orifice_diameter_m", 1e-9, 100),
                   ("box_xy_m", 1e-9, 1e3), ("box_z_lo_m", -1e3, 0), ("box_z_hi_m", 1e-9, 1e3))


def funnel_layout(case, s, d_max, density, apparatus) -> Layout:
    rep = {**DEFAULTS, **(s.repose or {})}
    half = math.radians(case.experiments.get("repose", {}).get("cone_angle_deg", 30.0))
    r_o = 0.5 * rep["orifice_diameters"] * apparatus
    z_tip = rep["tip_height_diameters"] * apparatus
    h_f = rep["funnel_height_diameters"] * apparatus
    r_top = r_o + h_f * math.tan(half)
    z_top = z_tip + h_f
    R_p = 0.5 * rep["plate_diameters"] * apparatus
    v_heap = math.pi / 3 * R_p**3 * math.tan(math.radians(HEAP_ANGLE_GUESS)) * 0.6
    v_solid = POUR_EXCESS * v_heap
    r_ins = r_top - 1.0 * d_max
    h_ins = v_solid / (s.insert_volume_fraction * math.pi * r_ins * r_ins)
    z_ins = z_top + 0.5 * d_max
    box_xy = max(R_p, r_top) + 2 * d_max
    geometry = dict(apparatus_length_m=apparatus, orifice_radius_m=r_o, orifice_diameter_m=2 * r_o, tip_z_m=z_tip, funnel_top_z_m=z_top,
                    funnel_top_radius_m=r_top, cone_half_angle_deg=math.degrees(half), plate_radius_m=R_p,
                    plate_diameter_m=2 * R_p, insert_radius_m=r_ins, insert_z_lo_m=z_ins, insert_z_hi_m=z_ins + h_ins,
                    box_xy_m=box_xy, box_z_lo_m=-1.0 * d_max, box_z_hi_m=z_ins + h_ins + 2 * d_max,
                    solid_volume_m3=v_solid, solid_mass_kg=v_solid * density)
    v_max = math.sqrt(2 * GRAVITY * (z_ins + h_ins))
    # time to pour: the fall plus the discharge time from Beverloo's law,
    # W = C rho_b sqrt(g) (D - k d)^2.5 (analysis/discharge.py); the settle cap is three times that
    rho_b = 0.6 * density
    w = BEVERLOO_C * rho_b * math.sqrt(GRAVITY) * max(2 * r_o - BEVERLOO_K * d_max, 0.5 * d_max) ** 2.5
    fall_time = math.sqrt(2 * (z_ins + h_ins) / GRAVITY) + geometry["solid_mass_kg"] / w
    return Layout(geometry, {"no_flow_fraction": NO_FLOW_FRACTION}, v_max, v_solid, fall_time)


def _frustum_triangles(r_bottom, r_top, z_bottom, z_top, n=48):
    t = np.linspace(0, 2 * np.pi, n + 1)
    tri = []
    for a, b in zip(t[:-1], t[1:]):
        p1 = (r_bottom * math.cos(a), r_bottom * math.sin(a), z_bottom)
        p2 = (r_bottom * math.cos(b), r_bottom * math.sin(b), z_bottom)
        p3 = (r_top * math.cos(b), r_top * math.sin(b), z_top)
        p4 = (r_top * math.cos(a), r_top * math.sin(a), z_top)
        tri += [(p1, p2, p3), (p1, p3, p4)]
    return np.array(tri)


def _disk_triangles(radius, z, n=48):
    t = np.linspace(0, 2 * np.pi, n + 1)
    return np.array([((0.0, 0.0, z), (radius * math.cos(a), radius * math.sin(a), z),
                      (radius * math.cos(b), radius * math.sin(b), z)) for a, b in zip(t[:-1], t[1:])])


def _stl_bytes(triangles, name) -> bytes:
    from stl import Mode as stl_mode
    from stl import mesh as stl_mesh

    m = stl_mesh.Mesh(np.zeros(len(triangles), dtype=stl_mesh.Mesh.dtype))
    m.vectors[:] = triangles
    m.update_normals()
    buf = io.BytesIO()
    # ASCII STL: what LIGGGHTS 3.8's mesh reader is documented and tested with
    m.save(name, fh=buf, mode=stl_mode.ASCII)
    return buf.getvalue()


def funnel_stl(setup) -> dict[str, bytes]:
    g = setup.geometry
    return {
        "funnel.stl": _stl_bytes(_frustum_triangles(g["orifice_radius_m"], g["funnel_top_radius_m"], g["tip_z_m"],
                                                    g["funnel_top_z_m"]), "funnel"),
        "plate.stl": _stl_bytes(_disk_triangles(g["plate_radius_m"], 0.0), "plate"),
    }


def read_discharge(folder: Path, meta: dict, total: int) -> dict:
    """The funnel's discharge time, rate and flow coefficient from the counts the deck printed per
    chunk; {} for a deck that printed none (clumps: LIGGGHTS refuses count() beside fix
    multisphere) or a funnel that never let most of its charge through."""
    where = str(Path(folder) / "stdout.txt")
    try:
        record = [(float(w[0]), float(w[1])) for w in printed_lines(folder, "funnel")]
    except (ValueError, IndexError):
        raise ReadError(f"{where}: a 'PACKCLI funnel' line is not a step and a count") from None
    if not record:
        return {}
    steps, counts = zip(*record)
    out = funnel_discharge(steps, counts, total=total, dt=meta["dt"], particle_mass=meta["mean_particle_mass"],
                           where=where)
    if out:
        g = meta["geometry"]
        # Beverloo's d: the mass-weighted mean diameter of the charge
        d = sum(c["mass_fraction"] * c["diameter_m"] for c in meta["classes"])
        c = flow_coefficient(out["discharge_kg_s"], solid_density=g["solid_mass_kg"] / g["solid_volume_m3"],
                             orifice_m=g["orifice_diameter_m"], diameter_m=d)
        if c == c:
            out["flow_coefficient"] = check_value("flow coefficient", c, *FLOW_COEFFICIENT_RANGE, where)
    return out


def read_repose(folder: Path, meta: dict) -> dict:
    g = meta["geometry"]
    where = str(Path(folder) / "heap.dump")
    frame = read_frames(folder, meta, "heap.dump")[-1]
    x, y, z, r = frame.spheres()
    inserted = inserted_count(folder)
    # what spills off the plate leaves the box and is removed: at most the inserted count remain
    check_population(frame.col("id"), r, radii=rendered_radii(meta), expected=inserted, exact=False, where=where)
    check_inside(x, y, z, r, kind="box", half_width=g["box_xy_m"], floor=g["box_z_lo_m"], top=g["box_z_hi_m"],
                 where=where)
    in_funnel = int(np.sum(z > g["tip_z_m"]))
    total = max(inserted, len(z))
    passed = 1.0 - in_funnel / total if total else 0.0
    result = {"inserted": total, "in_funnel": in_funnel, "passed_fraction": passed,
              "on_plate": int(np.sum((z <= g["tip_z_m"]) & (z > -0.5 * g["plate_radius_m"])))}
    result.update(read_discharge(folder, meta, total))
    if passed < NO_FLOW_FRACTION:
        raise NoFlow(f"no flow: the powder arched over the orifice ({100 * passed:.0f} % passed, "
                     f"orifice {g['orifice_diameter_m'] * 1e3:.3g} mm)", result)
    heap = z <= g["tip_z_m"]
    res = angle_of_repose(x[heap], y[heap], z[heap], r[heap], radius=g["plate_radius_m"], floor=0.0)
    d_max = 2.0 * float(r.max()) if len(r) else 0.0
    # a flank that does not fall outward, within its sectors' scatter, is a layer spread flat over
    # the plate (measured: spheres of rolling 0.1, a fitted -0.13 deg), no heap; one that rises
    # outward beyond that scatter is no outcome of a pour and fails the check below
    sem = res.get("repose_sem", float("nan"))
    flat = math.isfinite(res["repose_deg"]) and -2.0 * (sem if math.isfinite(sem) else 0.0) <= res["repose_deg"] <= 0.0
    if not math.isfinite(res["repose_deg"]) or flat or res.get("heap_height", 0.0) < 2.0 * d_max:
        # the outcome keeps what was on the plate, not an angle fitted to a pile that is no heap
        result.update({k: val for k, val in res.items() if k in ("heap_height", "sectors_fitted", "note")})
        raise NoHeap("no heap on the plate: the powder ran off it or spread flat (spheres without rolling "
                     "resistance or cohesion cannot hold a heap)", result)
    check_value("angle of repose", res["repose_deg"], *REPOSE_RANGE, where)
    # within one particle of the tip the heap's crest met the funnel (the paper case's most
    # adhesive S heap came to 2.5 diameters of it, having risen around the orifice: README 4c)
    if res["heap_height"] >= g["tip_z_m"] - d_max:
        result.update(res)
        raise HeapAtFunnel(f"the heap grew up to the funnel's tip (crest {res['heap_height'] * 1e3:.3g} mm, tip "
                           f"{g['tip_z_m'] * 1e3:.3g} mm): its angle is the apparatus', not the powder's; a taller "
                           "tip ([dem.repose] tip_height_diameters) measures it", result)
    result.update(res)
    return result


class Repose(Experiment):
    def layout(self, case, settings, d_max, density, apparatus, finest):
        return funnel_layout(case, settings, d_max, density, apparatus)

    def meshes(self, setup):
        return funnel_stl(setup)

    def plate(self, settings):
        rep = settings.repose or {}
        values = {prop: rep[key] for key, prop in PLATE_KEYS.items() if key in rep}
        return values or None

    def stages(self, protocol):
        return ["heap"]

    def settle_ke_ratio(self, settings):
        return (settings.repose or {}).get("settle_ke_ratio", HEAP_KE_FACTOR * settings.settle_ke_ratio)

    def default_mixtures(self, case):
        """Where an angle or a flow was measured (the pure powders' angles in the paper): a
        fines-rich funnel is the dearest run there is."""
        m = case.measurements
        labs = set(m[m.observable.isin(self.observables)].mixture) if len(m) else set()
        return [lab for lab in case.mixtures if lab in labs] or list(case.mixtures)

    def read_results(self, folder, meta):
        return read_repose(folder, meta)

    def within_run_se(self, result):
        # the SE of the mean over the heap's fitted sectors (analysis/repose.py); a discharge has
        # no estimator of its own and carries the scatter between seeds (analysis/discharge.py)
        flow = result.get("flow_coefficient")
        return {"repose_deg": result.get("repose_sem"),
                "flow_coefficient": None if flow is None else ONE_RUN_RELATIVE_SD * flow}


REPOSE = Repose(name="repose", template="repose_funnel.lmp.j2", observables=("repose_deg", "flow_coefficient"),
                result_columns=("repose_deg", "flow_coefficient"), lost_atoms="ignore", geometry_keys=REPOSE_GEOMETRY)
