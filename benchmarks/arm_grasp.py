"""The robosuite arms' grasp and stiffness: how the peg held by friction turns and slips in the
fingers under a force at its tip, and the stiffness at the TCP that the arm scene identifies.

For each arm (Panda, UR5e), as robosuite models it (its own gripper, grip force and soft
contact defaults) and as tadmp's arm scene sets it up (:meth:`ArmScene.for_robot`: the arm's
gripper and grip force, and ``PEG_CONTACT``), the peg held at the start pose is pushed at its
tip, across the fingers' closing axis and along it, by 1 to 16 N in steps held 0.3 s each;
the script reports the peg's tilt in the fingers and how far its centre has moved in them.
Then the stiffness the scene identifies (a +-3 N probe per axis) beside what robosuite's OSC
gains predict (``kp`` times the operational-space inertia at the grip site), and beside what the
arm does in contact: the peg brought down on the fixture's top face 10 mm beside the hole (at
2 mm/s, no noise), its setpoint then lowered in 1 mm steps held :data:`HOLD_S` each; the slope
of ``F_z`` against the setpoint is the stiffness a press meets. The TCP's offset from its setpoint
held at rest in free space, just above the face, comes with it.

Needs the ``arm`` extra (its own environment, docs/arms.md).

Run: python benchmarks/arm_grasp.py [--robots panda ur5e] [--json FILE.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from tadmp._files import atomic_write
from tadmp.sim.arm import ArmPegInHoleEnv, ArmScene

FORCES_N = (1.0, 2.0, 4.0, 8.0, 12.0, 16.0)
SOFT = {"solref": (0.02, 1.0), "solimp": (0.9, 0.95, 0.001), "solmix": 1.0}
"""MuJoCo's and robosuite's default contact parameters, for the peg."""
PRESS_STEPS_MM = (0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
HOLD_S = 1.5
"""The setpoint's depths under the face (mm) and how long each is held (s)."""


def press(robot: str) -> dict[str, Any]:
    """The peg pressed on the fixture's top face (see the module docstring)."""
    scene = ArmScene.for_robot(robot, noise_n=0.0)
    env = ArmPegInHoleEnv(scene, seed=0)
    top = scene.z_top
    above = np.array([scene.goal[0] + 0.010, scene.goal[1], top + 0.004])
    obs = env.reset(np.add(above, [0.0, 0.0, 0.05]))
    cmd = obs.position.copy()

    def go(target: np.ndarray, speed: float, hold_s: float) -> Any:
        nonlocal cmd
        o = obs
        while float(np.linalg.norm(target - cmd)) > 1e-9:
            d = target - cmd
            n, step = float(np.linalg.norm(d)), speed * env.control_dt
            cmd = cmd + (d if n <= step else d * step / n)
            o = env.step(cmd)
        for _ in range(int(hold_s / env.control_dt)):
            o = env.step(cmd)
        return o

    obs = go(above, 0.02, 1.0)
    free = cmd - obs.position
    steps = []
    for under in PRESS_STEPS_MM:
        obs = go(np.array([above[0], above[1], top - 1e-3 * under]), 0.002, HOLD_S)
        steps.append({"setpoint_under_face_mm": under, "force_n": obs.force.tolist(),
                      "tcp_under_face_mm": 1e3 * (top - float(obs.position[2]))})  # fmt: skip
    z = np.array([r["setpoint_under_face_mm"] for r in steps]) * 1e-3
    fz = np.array([r["force_n"][2] for r in steps])
    k = float(np.polyfit(z[1:], fz[1:], 1)[0])  # from the first step under the face on
    return {"free_offset_mm": (1e3 * free).tolist(), "steps": steps, "contact_stiffness_z_n_per_m": k}


def push(scene: ArmScene, direction: np.ndarray) -> list[dict[str, float]]:
    env = ArmPegInHoleEnv(scene, seed=0)
    start = np.add(env.scene.goal, [0.0, 0.0, 0.1])
    env.reset(start)
    d, b = env.data, env.peg_body
    rows = []
    for f_n in FORCES_N:
        for _ in range(300):
            tip = env.tip()
            f = direction * f_n
            d.xfrc_applied[b, :3] = f
            d.xfrc_applied[b, 3:] = np.cross(tip - d.xipos[b], f)
            env.step(start)
        lost = not env.holding
        rows.append({"force_n": f_n, "tilt_deg": env.peg_tilt(), "shift_mm": 1e3 * env.grasp_drift()[1],
                     "dropped": lost})  # fmt: skip
        if lost:
            break
    d.xfrc_applied[b] = 0.0
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", nargs="+", default=["panda", "ur5e"])
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    t0 = time.perf_counter()
    out: dict[str, Any] = {"forces_n": list(FORCES_N), "robots": {}}
    for robot in args.robots:
        env = ArmPegInHoleEnv(ArmScene.for_robot(robot), seed=0)
        env.reset(np.add(env.scene.goal, [0.0, 0.0, 0.1]))
        closing = env.closing_axis()
        across = np.cross([0.0, 0.0, 1.0], closing)
        rec: dict[str, Any] = {"identified_stiffness_n_per_m": env.stiffness.tolist(),
                               "osc_prediction_n_per_m": env.osc_prediction().tolist(),
                               "pushes": {}, "press": press(robot)}  # fmt: skip
        own = ArmScene.for_robot(robot)
        setups = (("robosuite's", ArmScene(robot=robot, peg_contact=dict(SOFT))),
                  (f"tadmp's ({own.gripper} gripper, "
                   + ("robosuite's grip" if own.grip_force is None else f"{own.grip_force:g} N grip")
                   + ", PEG_CONTACT)", own))  # fmt: skip
        for cname, scene in setups:
            for dname, direction in (("along the closing axis", closing),
                                     ("across it", across)):  # fmt: skip
                rows = push(scene, np.asarray(direction, dtype=float))
                rec["pushes"][f"{cname}, {dname}"] = rows
                print(f"{robot:6s} {cname:18s} {dname:22s} " + "  ".join(
                    f"{r['force_n']:g} N: {r['tilt_deg']:.2f} deg {r['shift_mm']:.2f} mm"
                    + (" DROPPED" if r["dropped"] else "") for r in rows))  # fmt: skip
        print(
            f"{robot:6s} stiffness at the TCP identified {np.round(env.stiffness)} N/m, "
            f"OSC's kp x inertia predicts {np.round(env.osc_prediction())} N/m; a press on the "
            f"face meets {rec['press']['contact_stiffness_z_n_per_m']:.0f} N/m along z; at rest "
            f"in free space the TCP sits {np.round(rec['press']['free_offset_mm'], 2)} mm off "
            "its setpoint (setpoint - TCP)"
        )
        out["robots"][robot] = rec
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    if args.json:
        with atomic_write(args.json, "w") as fh:
            json.dump(out, fh, indent=1)
            fh.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
