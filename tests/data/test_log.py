import numpy as np

from tadmp import ExecutionLog


def test_log_grows_in_chunks_and_round_trips(tmp_path):
    log = ExecutionLog(("a", "b"), extra=(("depth", 1),), chunk_rows=100)
    for i in range(250):
        row = log.next_row()
        row[log.columns["t"]] = i * 1e-3
        row[log.columns["stage"]] = i % 2
        row[log.columns["depth"]] = -i
    assert len(log) == 250
    assert log.nbytes == 3 * 100 * log.width * 8  # three chunks, no copies
    assert log["t"].shape == (250,)
    assert log["force"].shape == (250, 3)
    log.to_csv(tmp_path / "log.csv")
    back = ExecutionLog.from_csv(tmp_path / "log.csv")
    np.testing.assert_allclose(back.array(), log.array())
    assert back.stage_names_per_tick()[:3] == ["a", "b", "a"]


def test_atomic_write_gives_usual_permissions(tmp_path):
    import os
    import stat

    from tadmp._files import atomic_write

    with atomic_write(tmp_path / "x.txt", "w") as fh:
        fh.write("hi")
    mode = stat.S_IMODE(os.stat(tmp_path / "x.txt").st_mode)
    mask = os.umask(0)
    os.umask(mask)
    assert mode == 0o666 & ~mask


def test_the_pose_columns_round_trip_with_recording_names(tmp_path):
    log = ExecutionLog(("a", "b"), pose=True, extra=(("depth", 1),))
    for i in range(20):
        row = log.next_row()
        row[log.columns["t"]] = i * 1e-3
        row[log.columns["orientation"]] = [0.0, 0.0, np.sin(0.01 * i), np.cos(0.01 * i)]
        row[log.columns["torque"]] = [0.01 * i, 0.0, np.nan]
        row[log.columns["depth"]] = -i
    log.to_csv(tmp_path / "log.csv")
    header = (tmp_path / "log.csv").read_text().splitlines()[0].split(",")
    for name in ("qx", "qy", "qz", "qw", "tx", "ty", "tz", "command_qw", "command_wz", "depth"):
        assert name in header
    back = ExecutionLog.from_csv(tmp_path / "log.csv")
    assert back.pose and back.extra == (("depth", 1),)
    np.testing.assert_allclose(back.array(), log.array())  # NaN where NaN
    assert not ExecutionLog(("a", "b")).pose and "orientation" not in ExecutionLog(("a",)).columns


def test_a_log_of_an_earlier_release_names_the_replay_dmp_and_still_reads(tmp_path):
    """Logs written before 0.2 call the replay mode ``dmp``."""
    from tadmp.data.log import ExecutionLog

    log = ExecutionLog(("approach", "insertion"))
    row = log.next_row()
    row[0] = 1.0
    log.to_csv(tmp_path / "new.csv")
    text = (tmp_path / "new.csv").read_text()
    assert ",replay," in text
    (tmp_path / "old.csv").write_text(text.replace(",replay,", ",dmp,"))
    assert ExecutionLog.from_csv(tmp_path / "old.csv").mode_names_per_tick() == ["replay"]
