"""Learn from a ROS 2 bag: write a simulated demonstration into an mcap bag, train on the bag,
then read the same demonstration as another driver would record it (other topic names, no twist
topic) and classify it. Needs the ros2 and sim extras.

Run: python examples/ros2_bag.py   (writes demo.mcap, other.mcap and model.npz here)
"""

import numpy as np

from tadmp import TaskModel, load_demonstration, save_demonstration
from tadmp.data.bag import BagTopics, write_bag
from tadmp.model.classify import classify_recording
from tadmp.sim.scene import SceneParams
from tadmp.sim.teleop import teleop_demonstration

save_demonstration(teleop_demonstration(seed=0), "demo.mcap")  # pose, twist, wrench, stage topics
demo = load_demonstration("demo.mcap")  # streams aligned on the wrench stamps, labels from /stage
model = TaskModel.learn(demo, stiffness=np.array(SceneParams().stiffness))
model.save("model.npz")
print(f"trained on demo.mcap: {demo.n_samples} samples, stages {demo.samples_per_stage()}")

# the same motion from a driver that names its topics differently and publishes no twist
topics = BagTopics(pose="/robot/tcp_pose", twist=None, wrench="/ati/wrench")
write_bag(demo, "other.mcap", topics=topics)
other = load_demonstration("other.mcap", topics=topics)  # no twist: velocity estimated
result = classify_recording(model, other).summary()
print(f"other.mcap: stage accuracy {100 * result['accuracy']:.1f} %, "
      f"failure detected: {result['failure_detected']}")
