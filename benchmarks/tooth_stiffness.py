"""Cost of a tooth pair's stiffness curve from the geometry, against what a system costs now.

The curve (survey/gears/tooth_stiffness.py: both teeth generated, the potential energy
method along the path, the loaded extension) is computed once per (system, torque).
Measured side by side in one run, on one core, on system 1 (drawing data and tool
assumptions of tests/data/tooth_stiffness.toml): the sun-planet and ring-planet curves
(without and with relief, and their harmonics), the ISO 6336-1 estimate they replace
(single stiffness and rectangular wave of both meshes) and resolving the system from its
drawing (what every survey of a system file does once). Best of several runs each.
Run: python benchmarks/tooth_stiffness.py (a few seconds).
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
import tomllib
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core, as a survey worker has

from _results import markdown_table, write_section  # noqa: E402

from survey.gears import system_definition  # noqa: E402
from survey.gears.drawing import MeshData, iso_estimate  # noqa: E402
from survey.gears.stiffness import MeshStiffness, curve_mean  # noqa: E402
from survey.gears.tooth_pairs import mesh_pair_arguments  # noqa: E402
from survey.gears.tooth_stiffness import mesh_pair_stiffness  # noqa: E402

DATA = tomllib.loads(
    (Path(__file__).parents[1] / "tests" / "data" / "tooth_stiffness.toml").read_text()
)["system1"]
REPEATS = 20


def best_time(fn, repeats=REPEATS) -> float:
    """Seconds of the fastest of `repeats` runs (timeit's rule)."""
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def main():
    preset_file = system_definition("bahk2013-1")
    stated = {k: v for k, v in preset_file.stated.items() if "_stiffness_m" not in k}
    # the drawing only: the ISO 6336-1 estimate, so that resolving needs no tools (the
    # schema's default tip round does not fit system 1's 25 deg rack)
    iso = {m: MeshData("iso6336", (), ()) for m in ("sun", "ring")}
    definition = dataclasses.replace(preset_file, stated=stated, meshes=iso)
    overrides = {"face_width": DATA["face_width"]}
    q = definition.resolve(overrides).quantities
    load = q["torque"] / (q["n_planets"] * q["sun_base_radius"])

    # the tools and materials of tests/data/tooth_stiffness.toml (not in the paper)
    tools = ("dedendum_coefficient", "rack_fillet_radius_coefficient", "ring_cutter_teeth")
    system_1 = q | {name: DATA[name] for name in tools}
    for gear in ("sun", "planet", "ring"):
        for prop in ("youngs_modulus", "poisson_ratio"):
            system_1[f"{gear}_{prop}"] = DATA[prop]

    def curves(internal):
        bores = (
            (DATA["planet_bore_radius"], None)
            if internal
            else (DATA["sun_bore_radius"], DATA["planet_bore_radius"])
        )
        arguments = mesh_pair_arguments(
            system_1,
            "ring" if internal else "sun",
            face_width=DATA["face_width"],
            load=load,
            inner_radii=bores,
        )
        pairs = mesh_pair_stiffness(**arguments)
        return [MeshStiffness(curve_mean(p), pair=p, entry=0.0).harmonics(5) for p in pairs]

    def iso():
        for mesh in ("sun", "ring"):
            iso_estimate(q, mesh, DATA["face_width"])

    timings = {
        "sun-planet curves (without and with relief, harmonics)": best_time(lambda: curves(False)),
        "ring-planet curves (without and with relief, harmonics)": best_time(lambda: curves(True)),
        "ISO 6336-1 estimate of both meshes": best_time(iso, repeats=200),
        "resolving system 1 from its drawing": best_time(lambda: definition.resolve(overrides)),
    }
    both = (
        timings["sun-planet curves (without and with relief, harmonics)"]
        + timings["ring-planet curves (without and with relief, harmonics)"]
    )
    iso_s = timings["ISO 6336-1 estimate of both meshes"]
    resolve_s = timings["resolving system 1 from its drawing"]
    rows = [[name, f"{seconds * 1e3:.3g}"] for name, seconds in timings.items()]
    body = f"""
System 1 (face width {DATA["face_width"] * 1e3:.1f} mm, 1130 N m); one core
(OMP_NUM_THREADS=1); best of {REPEATS} runs (ISO: of 200).

{markdown_table(["step", "time [ms]"], rows)}

Both meshes' curves: {both * 1e3:.3g} ms, {both / resolve_s:.3g}x resolving the system
from its drawing and {both / iso_s:.3g}x the ISO 6336-1 estimate they replace.
"""
    write_section("Tooth stiffness from the geometry", body)
    print(body)


if __name__ == "__main__":
    main()
