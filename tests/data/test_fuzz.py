"""Property tests: on any text, the recording and labels loaders raise DataError or succeed."""

from __future__ import annotations

import warnings

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tadmp import DataError, Demonstration, load_demonstration
from tadmp.data.labels import read_labels

HEADER = "t,x,y,z,vx,vy,vz,fx,fy,fz"
cell = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-10**6, 10**6).map(str),
    st.sampled_from(["", "nan", "inf", "-inf", "1e400", "x", " ", "0x10", "1,2", '"3"', "approach"]),
    st.text(max_size=6),
)
row = st.lists(cell, min_size=0, max_size=12).map(",".join)
header = st.one_of(
    st.just(HEADER),
    st.just(HEADER + ",stage"),
    st.just("t,x,y,z,fx,fy,fz"),
    st.lists(st.sampled_from(["t", "x", "y", "z", "vx", "fx", "fy", "fz", "stage", "T", "x "]),
             max_size=11).map(",".join),
    st.text(max_size=40),
)
csv_text = st.tuples(header, st.lists(row, max_size=30)).map(lambda hr: "\n".join([hr[0], *hr[1]]))


def _well_formed_rows(n: int) -> list[str]:
    return [f"{0.01 * i},0.1,0,{0.3 - 1e-3 * i},0,0,-0.1,0,0,1" for i in range(n)]


valid_prefix_then_junk = st.tuples(st.integers(10, 40), st.lists(row, min_size=1, max_size=3)).map(
    lambda nr: "\n".join([HEADER, *_well_formed_rows(nr[0]), *nr[1]])
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=st.one_of(csv_text, valid_prefix_then_junk, st.binary(max_size=200).map(lambda b: b.decode("latin-1"))))
def test_csv_loader_raises_only_data_error(tmp_path, text):
    path = tmp_path / "fuzz.csv"
    path.write_text(text, encoding="utf-8")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # UnitsWarning on huge values is expected, not an error
        try:
            demo = load_demonstration(path)
        except DataError:
            return
    assert isinstance(demo, Demonstration)
    assert np.all(np.diff(demo.t) > 0)
    assert np.isfinite(demo.position).all() and np.isfinite(demo.force).all() and np.isfinite(demo.velocity).all()


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=st.one_of(
    st.text(max_size=200),
    st.lists(st.fixed_dictionaries({"name": st.text(max_size=5),
                                    "start": st.one_of(st.floats(), st.text(max_size=3)),
                                    "end": st.one_of(st.floats(), st.none())}), max_size=4)
    .map(lambda ivs: "stages: " + repr(ivs).replace("'", '"')),
))  # fmt: skip
def test_labels_loader_raises_only_data_error(tmp_path, text):
    path = tmp_path / "fuzz.yaml"
    path.write_text(text, encoding="utf-8")
    try:
        intervals = read_labels(path)
    except DataError:
        return
    assert all(iv.end >= iv.start for iv in intervals)  # a one-sample stage may have start == end


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.binary(max_size=400), suffix=st.sampled_from([".mcap", ".db3"]), keep=st.integers(0, 4000))
def test_bag_reader_raises_only_data_error_on_damaged_bags(tmp_path, data, suffix, keep):
    import pytest

    pytest.importorskip("rosbags")
    from tadmp.data.bag import write_bag

    good = tmp_path / f"good{suffix}"
    if not good.exists():
        t = np.arange(50) * 1e-3
        write_bag(Demonstration(t=t, position=np.zeros((50, 3)) + t[:, None], velocity=None,
                                force=np.ones((50, 3))), good)  # fmt: skip
    raw = good.read_bytes()
    path = tmp_path / f"bad{suffix}"
    path.write_bytes(raw[: keep % (len(raw) + 1)] + data)  # a cut, then garbage
    try:
        demo = load_demonstration(path)
    except DataError:
        return
    assert demo.n_samples >= 10 and np.isfinite(demo.position).all()
