"""Learn from one (simulated) demonstration, execute with a misaligned peg, read the result.

Run: python examples/quickstart.py   (needs the sim extra: pip install -e ".[sim]")
"""

import numpy as np

from tadmp import TaskModel
from tadmp.sim.case import SimCase, run_case
from tadmp.sim.teleop import teleop_demonstration

demo = teleop_demonstration(seed=0)  # or tadmp.load_demonstration("demo.csv", labels="l.yaml")
model = TaskModel.learn(demo, stiffness=np.array([3000.0, 3000.0, 2000.0]))  # N/m of the robot
run = run_case(model, SimCase(offset_m=0.003, direction_deg=0.0))  # peg 3 mm off in the gripper
s = run.summary
print(f"success={s['success']} depth={s['final_depth_mm']:.1f} mm stage accuracy "
      f"{100 * s['stage_accuracy']:.1f} %")  # fmt: skip
for event in s["events"]:
    print(f"{event['t']:6.1f} s  {event['message']}")
run.log.to_csv("quickstart_run.csv")  # every tick: observation, stage, distance, mode, command
