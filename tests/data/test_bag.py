"""ROS 2 bags: round trips over storages and versions, alignment of streams, and every bad bag."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("rosbags")

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from tadmp import DataError, Demonstration, load_demonstration, save_demonstration
from tadmp.data.bag import BagTopics, is_bag, read_bag, write_bag, write_log_bag
from tadmp.data.log import ExecutionLog

STORE = get_typestore(Stores.ROS2_JAZZY)
T = STORE.types


def small_demo(n: int = 600, rate: float = 1000.0) -> Demonstration:
    t = np.arange(n) / rate
    p = np.column_stack([0.1 * t, -0.05 * t**2, 0.3 - 0.02 * t])
    v = np.column_stack([0.1 + 0 * t, -0.1 * t, -0.02 + 0 * t])
    f = np.column_stack([np.sin(t), np.cos(3 * t), 2.0 + t])
    labels = np.repeat([0, 1, 2], [n // 3, n // 3, n - 2 * (n // 3)])
    return Demonstration(t=t, position=p, velocity=v, force=f, labels=labels)


def stamp(ns):
    return T["builtin_interfaces/msg/Time"](sec=int(ns) // 10**9, nanosec=int(ns) % 10**9)


def header(ns):
    return T["std_msgs/msg/Header"](stamp=stamp(ns), frame_id="world")


def vec(x, y, z):
    return T["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))


def pose_msg(ns, p, q=(0.0, 0.0, 0.0, 1.0)):
    pose = T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=float(p[0]), y=float(p[1]), z=float(p[2])),
        orientation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]),
    )
    return T["geometry_msgs/msg/PoseStamped"](header=header(ns), pose=pose)


def wrench_msg(ns, f, tau=(0, 0, 0)):
    w = T["geometry_msgs/msg/Wrench"](force=vec(*f), torque=vec(*tau))
    return T["geometry_msgs/msg/WrenchStamped"](header=header(ns), wrench=w)


def write_raw(path, streams, storage=StoragePlugin.MCAP, version=9):
    """streams: {topic: (msgtype, [(log_ns, msg), ...])}"""
    with Writer(path, version=version, storage_plugin=storage) as w:
        for topic, (msgtype, msgs) in streams.items():
            c = w.add_connection(topic, msgtype, typestore=STORE)
            for ns, m in msgs:
                w.write(c, ns, STORE.serialize_cdr(m, msgtype))
    return path


def linear_streams(pose_rate=500, wrench_rate=1000, dur=1.0, pose_ns=None):
    pose = [(int(i * 1e9 / pose_rate), pose_msg(i * 1e9 / pose_rate, (i / pose_rate, 0, 0.3)))
            for i in range(int(dur * pose_rate) + 1)]  # fmt: skip
    wrench = [(int(i * 1e9 / wrench_rate), wrench_msg(i * 1e9 / wrench_rate, (0, 0, 1 + i / wrench_rate)))
              for i in range(int(dur * wrench_rate) + 1)]  # fmt: skip
    return {
        "/current_pose": ("geometry_msgs/msg/PoseStamped", pose),
        "/ft_sensor_wrench": ("geometry_msgs/msg/WrenchStamped", wrench),
    }


@pytest.mark.parametrize("version", [8, 9])
@pytest.mark.parametrize("name", ["d.mcap", "d.db3", "bagfolder"])
def test_round_trip_every_storage_and_version(tmp_path, name, version):
    demo = small_demo()
    path = tmp_path / name
    write_bag(demo, path, version=version)
    assert is_bag(path)
    assert path.is_dir() == (name == "bagfolder")
    back = read_bag(path)
    np.testing.assert_allclose(back.t, demo.t, atol=1e-9)
    np.testing.assert_array_equal(back.position, demo.position)
    np.testing.assert_array_equal(back.velocity, demo.velocity)
    np.testing.assert_array_equal(back.force, demo.force)
    assert back.labels.tolist() == demo.labels.tolist()
    assert back.stage_names == demo.stage_names
    assert [p.name for p in tmp_path.iterdir()] == [name]  # no temporary left behind


def test_save_and_load_by_extension_with_labels_yaml_and_goal(tmp_path):
    demo = small_demo()
    save_demonstration(demo, tmp_path / "d.mcap")
    (tmp_path / "l.yaml").write_text(
        "stages: [{name: a, start: 0.0, end: 0.3}, {name: b, start: 0.3, end: 0.599}]"
    )
    back = load_demonstration(tmp_path / "d.mcap", labels=tmp_path / "l.yaml", goal=np.ones(3))
    assert back.stage_names == ("a", "b")
    assert back.labels[0] == 0 and back.labels[-1] == 1
    np.testing.assert_array_equal(back.goal, np.ones(3))


def test_streams_at_different_rates_are_aligned_on_the_wrench_clock(tmp_path):
    path = write_raw(tmp_path / "r.mcap", linear_streams(pose_rate=200, wrench_rate=1000))
    d = read_bag(path)
    assert d.n_samples == 1001  # the wrench clock
    # pose x = t, sampled at 200 Hz: linear interpolation is exact on the 1 kHz clock
    np.testing.assert_allclose(d.position[:, 0], d.t, atol=1e-12)
    np.testing.assert_allclose(d.force[:, 2], 1 + d.t, atol=1e-12)
    # no twist topic: velocity estimated from position
    np.testing.assert_allclose(d.velocity[:, 0], 1.0, atol=1e-6)


def test_uniform_clock_and_overlap_only(tmp_path):
    streams = linear_streams(pose_rate=1000, wrench_rate=1000, dur=1.0)
    streams["/current_pose"] = ("geometry_msgs/msg/PoseStamped", streams["/current_pose"][1][200:])
    d = read_bag(write_raw(tmp_path / "r.db3", streams, storage=StoragePlugin.SQLITE3), rate_hz=250)
    assert d.n_samples == 201  # 0.2 .. 1.0 s at 250 Hz: only where both streams have data
    np.testing.assert_allclose(np.diff(d.t), 0.004, atol=1e-12)
    np.testing.assert_allclose(d.position[:, 0], 0.2 + d.t, atol=1e-12)


def test_out_of_order_duplicate_and_unstamped_messages(tmp_path):
    s = linear_streams(pose_rate=1000, wrench_rate=1000, dur=0.1)
    wrench = s["/ft_sensor_wrench"][1]
    wrench[10], wrench[11] = wrench[11], wrench[10]  # out of order
    wrench.insert(21, (wrench[20][0], wrench_msg(wrench[20][0], (9, 9, 9))))  # repeated stamp
    # a pose stream without header stamps: the bag's receive time is used
    unstamped = [(ns, pose_msg(0, (m.pose.position.x, 0, 0.3))) for ns, m in s["/current_pose"][1]]
    s["/current_pose"] = ("geometry_msgs/msg/PoseStamped", unstamped)
    d = read_bag(write_raw(tmp_path / "o.mcap", s))
    assert d.n_samples == 101
    assert np.all(np.diff(d.t) > 0)
    np.testing.assert_allclose(d.force[:, 2], 1 + d.t, atol=1e-12)  # (9, 9, 9) dropped
    np.testing.assert_allclose(d.position[:, 0], d.t, atol=1e-12)


def test_tool_frame_force_is_rotated_into_the_world(tmp_path):
    yaw90 = (0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4))
    n = 20
    s = {
        "/current_pose": ("geometry_msgs/msg/PoseStamped",
                          [(i * 10**6, pose_msg(i * 10**6, (0, 0, 0.3), yaw90)) for i in range(n)]),
        "/ft_sensor_wrench": ("geometry_msgs/msg/WrenchStamped",
                              [(i * 10**6, wrench_msg(i * 10**6, (1, 0, 0))) for i in range(n)]),
    }  # fmt: skip
    path = write_raw(tmp_path / "f.mcap", s)
    np.testing.assert_allclose(read_bag(path).force[0], [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(
        read_bag(path, force_frame="tool").force, [[0, 1, 0]] * n, atol=1e-12
    )


def test_a_raw_sensor_bag_reads_as_the_environments_force(tmp_path):
    # a tool pointing down and turning about its axis, a sensor turned 30 deg on it, a 1.2 kg tool
    # and a bias: the first 0.3 s still in free space (the tare), then a press of 5 N
    from scipy.spatial.transform import Rotation

    from tadmp.data.wrench import SensorModel

    sensor = SensorModel(frame="tool", rotation=Rotation.from_euler("z", 30, degrees=True).as_quat(),
                         tool_mass_kg=1.2, tool_com_m=np.array([0.0, 0.0, 0.05]),
                         bias=np.array([3.0, -2.0, 5.0, 0.1, -0.1, 0.0]))  # fmt: skip
    n = 1000
    t = np.arange(n) * 1e-3
    yaw = np.where(t < 0.3, 0.0, 90.0 * (t - 0.3))
    q = (Rotation.from_euler("x", 180, degrees=True) * Rotation.from_euler("z", yaw[:, None], degrees=True)).as_quat()
    f_env = np.where(t[:, None] < 0.3, 0.0, [0.0, 0.0, 5.0])
    f_s, tau_s = sensor.reading(f_env, q)
    s = {
        "/current_pose": ("geometry_msgs/msg/PoseStamped",
                          [(i * 10**6, pose_msg(i * 10**6, (0, 0, 0.3), tuple(q[i]))) for i in range(n)]),
        "/ft_sensor_wrench": ("geometry_msgs/msg/WrenchStamped",
                              [(i * 10**6, wrench_msg(i * 10**6, f_s[i], tau_s[i])) for i in range(n)]),
    }  # fmt: skip
    path = write_raw(tmp_path / "raw.mcap", s)
    unknown_bias = SensorModel(frame="tool", rotation=sensor.rotation, tool_mass_kg=1.2,
                               tool_com_m=sensor.tool_com_m)  # fmt: skip
    demo = load_demonstration(path, sensor=unknown_bias, tare_s=0.2)
    np.testing.assert_allclose(demo.force, f_env, atol=1e-6)
    assert np.abs(read_bag(path).force - f_env).max() > 10  # read as it is, it is not
    # the raw recording as a CSV with its orientation columns reads the same
    raw = read_bag(path)
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", raw.orientation, q)), 1.0, atol=1e-9)
    again = load_demonstration(save_csv(tmp_path, raw), sensor=unknown_bias, tare_s=0.2)
    np.testing.assert_allclose(again.force, f_env, atol=1e-6)
    with pytest.raises(DataError, match="needs the TCP's orientation"):
        load_demonstration(save_csv(tmp_path, raw.replace(orientation=None)), sensor=unknown_bias)
    moving = write_raw(tmp_path / "moving.mcap", {
        "/current_pose": ("geometry_msgs/msg/PoseStamped",
                          [(i * 10**6, pose_msg(i * 10**6, (0.01 * i * 1e-3, 0, 0.3))) for i in range(n)]),
        "/ft_sensor_wrench": s["/ft_sensor_wrench"]})  # fmt: skip
    with pytest.raises(DataError, match="the tool moved 2.0 mm in the first 0.2 s"):
        read_bag(moving, tare_s=0.2)


def save_csv(tmp_path, demo):
    path = tmp_path / "d.csv"
    save_demonstration(demo, path)
    return path


def test_stage_topic_gives_labels(tmp_path):
    s = linear_streams(dur=0.5)
    string = "std_msgs/msg/String"
    s["/stage"] = (
        string,
        [(0, T[string](data="approach")), (int(0.2e9), T[string](data="insertion"))],
    )
    d = read_bag(write_raw(tmp_path / "s.mcap", s))
    assert d.stage_names == ("approach", "insertion")
    assert d.labels[d.t < 0.2].max() == 0 and d.labels[d.t >= 0.2].min() == 1
    with pytest.raises(DataError, match="unknown stages"):
        read_bag(tmp_path / "s.mcap", stage_names=("approach", "alignment"))


def test_custom_topic_names(tmp_path):
    demo = small_demo()
    topics = BagTopics(pose="/robot/pose", twist=None, wrench="ft", stage=None)
    write_bag(demo, tmp_path / "c.mcap", topics=topics)
    back = read_bag(tmp_path / "c.mcap", topics=topics)
    np.testing.assert_array_equal(back.position, demo.position)
    assert back.labels is None
    with pytest.raises(
        DataError,
        match="no topic '/current_pose'.*present: /ft \\[geometry_msgs/msg/WrenchStamped\\]",
    ):
        read_bag(tmp_path / "c.mcap")


# ------------------------------------------------------------------------------- bad bags
def test_wrong_message_type(tmp_path):
    s = linear_streams(dur=0.1)
    s["/current_pose"] = ("geometry_msgs/msg/WrenchStamped", s["/ft_sensor_wrench"][1])
    with pytest.raises(
        DataError,
        match="'/current_pose' has type geometry_msgs/msg/WrenchStamped, expected geometry_msgs/msg/PoseStamped",
    ):
        read_bag(write_raw(tmp_path / "w.mcap", s))


def test_empty_bags(tmp_path):
    with pytest.raises(DataError, match="no topic '/current_pose'.*topics present: none"):
        read_bag(write_raw(tmp_path / "e.mcap", {}))
    s = linear_streams(dur=0.1)
    s["/ft_sensor_wrench"] = ("geometry_msgs/msg/WrenchStamped", [])
    with pytest.raises(DataError, match="no messages on '/ft_sensor_wrench'"):
        read_bag(write_raw(tmp_path / "e2.db3", s, storage=StoragePlugin.SQLITE3))
    s = linear_streams(dur=0.004)
    with pytest.raises(DataError, match="only 5 samples"):
        read_bag(write_raw(tmp_path / "e3.mcap", s))


@pytest.mark.parametrize("suffix", [".mcap", ".db3"])
def test_truncated_and_corrupt_files(tmp_path, suffix):
    path = tmp_path / f"d{suffix}"
    write_bag(small_demo(), path)
    data = path.read_bytes()
    for i, cut in enumerate((len(data) // 2, 100, 3)):
        bad = tmp_path / f"cut{i}{suffix}"
        bad.write_bytes(data[:cut])
        with pytest.raises(DataError, match=f"cut{i}"):
            read_bag(bad)
    garbage = tmp_path / f"garbage{suffix}"
    garbage.write_bytes(bytes(range(256)) * 40)
    with pytest.raises(DataError, match="not a readable ROS 2 bag|could not be read"):
        read_bag(garbage)


def test_bag_folder_without_storage(tmp_path):
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "metadata.yaml").write_text("rosbag2_bagfile_information: {version: 9}\n")
    with pytest.raises(DataError, match="not a readable ROS 2 bag"):
        load_demonstration(tmp_path / "b")


def test_failed_write_leaves_nothing(tmp_path, monkeypatch):
    from tadmp.data import bag

    demo = small_demo()
    path = tmp_path / "d.mcap"
    write_bag(demo, path)
    before = path.read_bytes()
    calls = {"n": 0}
    real = bag._Messages.wrench

    def failing(self, ns, f, tau=None):
        calls["n"] += 1
        if calls["n"] > 100:
            raise OSError("disk full")
        return real(self, ns, f, tau)

    monkeypatch.setattr(bag._Messages, "wrench", failing)
    with pytest.raises(OSError, match="disk full"):
        write_bag(demo, path)
    assert path.read_bytes() == before
    with pytest.raises(OSError, match="disk full"):
        write_bag(demo, tmp_path / "new_folder")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.mcap"]


def test_execution_log_bag_reads_as_a_recording(tmp_path):
    log = ExecutionLog(("approach", "alignment", "insertion"))
    for i in range(50):
        row = log.next_row()
        row[log.columns["t"]] = 0.001 * i
        row[log.columns["position"]] = [0.1, 0.0, 0.3 - 1e-4 * i]
        row[log.columns["force"]] = [0, 0, 0.1 * i]
        row[log.columns["stage"]] = 0 if i < 30 else 2
        row[log.columns["mode"]] = 0 if i < 40 else 2
        row[log.columns["command_position"]] = [0.1, 0.0, 0.3 - 1e-4 * (i + 1)]
    write_log_bag(log, tmp_path / "run.mcap")
    d = read_bag(tmp_path / "run.mcap")
    np.testing.assert_array_equal(d.position, log["position"])
    np.testing.assert_array_equal(d.force, log["force"])
    assert d.stage_names == ("approach", "insertion")
    from rosbags.rosbag2 import Reader

    with Reader(tmp_path / "run.mcap") as r:
        topics = {c.topic: c.msgcount for c in r.connections}
        status = [STORE.deserialize_cdr(raw, c.msgtype).data
                  for c, _, raw in r.messages() if c.topic == "/status"]  # fmt: skip
    assert topics["/target_frame"] == 50 and topics["/target_twist"] == 50
    assert status == ['{"mode": "replay"}', '{"mode": "done"}']
    with pytest.raises(DataError, match="empty"):
        write_log_bag(ExecutionLog(("a", "b")), tmp_path / "empty.mcap")


def test_an_execution_log_bag_keeps_orientation_and_torque(tmp_path):
    from scipy.spatial.transform import Rotation

    log = ExecutionLog(("approach", "insertion"), pose=True)
    q = Rotation.from_rotvec(np.outer(np.linspace(0, 0.4, 60), [0.1, 0.2, 1.0])).as_quat()
    for i in range(60):
        row = log.next_row()
        row[log.columns["t"]] = 0.001 * i
        row[log.columns["position"]] = [0.1, 0.0, 0.3 - 1e-4 * i]
        row[log.columns["stage"]] = 0 if i < 30 else 1
        row[log.columns["orientation"]] = q[i]
        row[log.columns["torque"]] = [0.02, -0.01 * i, 0.003] if i != 5 else np.nan
        row[log.columns["command_orientation"]] = q[min(i + 1, 59)]
        row[log.columns["command_angular_velocity"]] = [0.0, 0.0, 0.1 * i]
    write_log_bag(log, tmp_path / "run.mcap")
    d = read_bag(tmp_path / "run.mcap")
    np.testing.assert_allclose(d.orientation * np.sign(d.orientation[:, 3:]), q * np.sign(q[:, 3:]),
                               atol=1e-12)  # fmt: skip
    expected = log["torque"].copy()
    expected[5] = 0.0  # not measured: zeros, as a log without the columns writes
    np.testing.assert_allclose(d.torque, expected, atol=1e-12)
    from rosbags.rosbag2 import Reader

    with Reader(tmp_path / "run.mcap") as r:
        frames, twists = [], []
        for c, _, raw in r.messages():
            if c.topic == "/target_frame":
                o = STORE.deserialize_cdr(raw, c.msgtype).pose.orientation
                frames.append([o.x, o.y, o.z, o.w])
            elif c.topic == "/target_twist":
                twists.append(STORE.deserialize_cdr(raw, c.msgtype).twist.angular.z)
    np.testing.assert_allclose(frames, log["command_orientation"], atol=1e-12)
    np.testing.assert_allclose(twists, 0.1 * np.arange(60), atol=1e-12)


@pytest.mark.parametrize("name", ["demo.mcap", "demo.db3", "demo_bag"])
def test_the_controllers_stiffness_travels_in_the_bag(tmp_path, name):
    demo = small_demo().replace(stiffness=np.array([3000.0, 3000.0, 2000.0]))
    write_bag(demo, tmp_path / name)
    np.testing.assert_array_equal(read_bag(tmp_path / name).stiffness, [3000.0, 3000.0, 2000.0])
    write_bag(small_demo(), tmp_path / f"plain_{name}")
    assert read_bag(tmp_path / f"plain_{name}").stiffness is None


def test_a_bad_recording_info_message_is_refused(tmp_path):
    streams = linear_streams()
    info = T["std_msgs/msg/String"](data='{"stiffness_n_per_m": [1, 2]}')
    streams["/recording_info"] = ("std_msgs/msg/String", [(0, info)])
    with pytest.raises(DataError, match="stiffness_n_per_m must be 3 numbers"):
        read_bag(write_raw(tmp_path / "short", streams))
    streams["/recording_info"] = ("std_msgs/msg/String", [(0, T["std_msgs/msg/String"](data="{"))])
    with pytest.raises(DataError, match="recording_info message is not JSON"):
        read_bag(write_raw(tmp_path / "broken", streams))
    streams["/recording_info"] = ("std_msgs/msg/String", [(0, T["std_msgs/msg/String"](data="{}"))])
    assert read_bag(write_raw(tmp_path / "silent", streams)).stiffness is None


def test_the_demonstrations_setpoints_travel_in_the_bag_on_the_topic_named(tmp_path):
    demo = small_demo()
    sent = demo.position + np.array([1e-3, -2e-4, 7e-4])
    topics = BagTopics(command="/teleop/target_pose")
    write_bag(demo.replace(command=sent), tmp_path / "demo.mcap", topics=topics)
    np.testing.assert_allclose(read_bag(tmp_path / "demo.mcap", topics=topics).command, sent,
                               atol=1e-12)  # fmt: skip
    assert read_bag(tmp_path / "demo.mcap").command is None  # no topic named: none read
    write_bag(demo, tmp_path / "plain.mcap")  # a topic named and not in the bag: said so
    with pytest.raises(DataError, match=r"no topic '/teleop/target_pose' in the bag.*--topic command"):
        read_bag(tmp_path / "plain.mcap", topics=topics)
