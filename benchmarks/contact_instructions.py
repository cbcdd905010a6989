"""Instructions per MuJoCo contact step, counted by valgrind: a measure of the physics' cost that
does not drift with this VM's speed (wall time does, by up to 1.5x within minutes).

Run: python benchmarks/contact_instructions.py [--steps 2000]
Needs valgrind (Debian package ``valgrind``). For each variant of the scene it presses the peg, held
3 mm off-centre, on the hole's rim, then circles it 2 mm along the rim (4 to 8 contacts), and
counts the machine instructions spent inside ``mj_step`` (callgrind ``--toggle-collect``). Prints
one JSON object: instructions per step and the mean number of contacts and solver iterations.
Variants: ``scene`` (the product's scene), ``islands_on`` (MuJoCo's constraint islands back on).
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

VARIANTS = ("scene", "islands_on")


def step_in_contact(variant: str, steps: int) -> dict[str, float]:
    """The scripted contact of the module docstring: 1500 steps to settle on the rim, then
    ``steps`` along it; returns their mean contacts and solver iterations."""
    import mujoco
    import numpy as np

    from tadmp.sim.scene import SceneParams, build_scene_xml

    p = SceneParams(grasp_offset=(0.003, 0.0))
    m = mujoco.MjModel.from_xml_string(build_scene_xml(p))
    if variant == "islands_on":
        m.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_ISLAND)
    d = mujoco.MjData(m)
    goal = np.array(p.goal)
    d.qpos[:3] = d.ctrl[:3] = goal + np.array([0.0, 0.0, 0.04])
    mujoco.mj_forward(m, d)
    press = goal + np.array([0.0, 0.0, 0.025])  # 5 mm below the rim: about 10 N
    d.ctrl[:3] = press
    for _ in range(1500):  # settle on the rim (count() subtracts these steps)
        mujoco.mj_step(m, d)
    ncon, niter = 0, 0
    for i in range(steps):
        w = 2 * np.pi * i / 2000
        d.ctrl[0] = press[0] + 0.002 * np.cos(w)
        d.ctrl[1] = press[1] + 0.002 * np.sin(w)
        mujoco.mj_step(m, d)
        ncon += d.ncon
        niter += int(d.solver_niter[0])
    n = max(steps, 1)
    return {"mean_contacts": ncon / n, "mean_solver_iterations": niter / n}


def count(variant: str, steps: int, valgrind: str) -> dict[str, float]:
    """Run :func:`step_in_contact` under callgrind for ``1500 + steps`` and ``1500`` steps; the
    difference divided by ``steps`` is the cost of one step in sliding contact."""
    totals = []
    means: dict[str, float] = {}
    for n in (steps, 0):
        with tempfile.TemporaryDirectory() as tmp:
            cmd = [valgrind, "--tool=callgrind", "--toggle-collect=mj_step", "--trace-children=yes",
                   f"--callgrind-out-file={Path(tmp) / 'cg.%p'}", sys.executable, __file__,
                   "--child", variant, "--steps", str(n)]  # fmt: skip
            out = subprocess.run(cmd, capture_output=True, text=True, check=True)
        collected = [int(x) for x in re.findall(r"Collected : (\d+)", out.stderr)]
        if not collected:
            raise RuntimeError(f"no instruction count in valgrind's output:\n{out.stderr[-2000:]}")
        totals.append(max(collected))  # the Python process, not a helper it started
        if n:
            means = json.loads(out.stdout)
    return {"instructions_per_step": (totals[0] - totals[1]) / steps, **means}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--steps", type=int, default=2000, help="steps in sliding contact (2000)")
    ap.add_argument("--child", choices=VARIANTS, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child is not None:
        print(json.dumps(step_in_contact(args.child, args.steps)))
        return
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        sys.exit("contact_instructions.py needs valgrind (apt install valgrind)")
    print(json.dumps({v: count(v, args.steps, valgrind) for v in VARIANTS}, indent=2))


if __name__ == "__main__":
    main()
