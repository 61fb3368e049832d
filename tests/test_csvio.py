import math
import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from eha_cosim.eha import CHANNELS
from eha_cosim.errors import InputError
from eha_cosim.results import Result, read_csv, write_csv
from eha_cosim.results.csvio import parse_csv_text

GOOD = (
    "time[s], x_ref[mm], x[mm], w[rpm], p_a[bar], p_b[bar], T_ext[N.m]\n"
    "0, 0, 0.01, 0, 3.5, 3.5, 0\n"
    "0.001, 20, 0.02, 3000, 36, 3.5, 110\n"
)


def test_read_units_to_si(tmp_path):
    p = tmp_path / "m.csv"
    p.write_text(GOOD)
    r = read_csv(p, required=["x", "p_a"], channels=CHANNELS)
    assert np.allclose(r.time, [0, 0.001])
    assert r["x_ref"][1] == pytest.approx(0.02)
    assert r["w"][1] == pytest.approx(2 * math.pi * 50)
    assert r["p_a"][1] == pytest.approx(36e5)
    assert r["T_ext"][1] == 110
    assert r.meta["header_units"]["x"] == "mm"
    # a variable name finds its standard channel
    assert r["LoadBench.x_lvdt"] is r["x"]


def test_no_units_is_si_and_comments():
    r = parse_csv_text("# measured 2020\ntime,x,v\n\n0,0.001,0\n# mid\n1,0.002,0.1\n")
    assert r["x"][1] == 0.002 and r["v"][1] == 0.1


@pytest.mark.parametrize(
    "text,key,line,words",
    [
        ("", None, None, "empty"),
        ("# only a comment\n", None, 1, "empty"),
        ("time,x\n", None, 1, "no data rows"),
        ("time[s],x[mm]\n0,1\n0,2\n", "time", 3, "not strictly increasing"),
        ("time[s],x[mm]\n0,1\n1,nan\n", "x", 3, "NaN"),
        ("time[s],x[mm]\n0,1\n1,\n", "x", 3, "empty field"),
        ("time[s],x[mm]\n0,1\n1,abc\n", "x", 3, "expected a number"),
        ("time[s],x[furlong]\n0,1\n", "x", 1, "unknown unit"),
        ("time[s],x[s]\n0,1\n", "x", 1, "expected a length"),
        ("time[s],x[mm]\n0,1,2\n", None, 2, "fields"),
        ("t[s],x[mm]\n0,1\n", "time", 1, "no 'time' column"),
        ("time[s],x[mm],x[mm]\n0,1,1\n", "x", 1, "duplicate"),
        ("time[s],p_a[bar]\n0,1\n", "p_b", 1, "missing required column"),
        ("time[s],x[mm]\n0,inf\n", "x", 2, "infinite"),
    ],
)
def test_bad(text, key, line, words):
    with pytest.raises(InputError) as e:
        parse_csv_text(
            text,
            "m.csv",
            required=["x"] if "p_a" not in text else ["p_a", "p_b"],
            channels=CHANNELS,
        )
    err = e.value
    assert words in str(err) and err.file == "m.csv"
    assert err.key == key and err.line == line, str(err)


def test_missing_and_binary_files(tmp_path):
    with pytest.raises(InputError, match="file not found"):
        read_csv(tmp_path / "nope.csv")
    (tmp_path / "b.csv").write_bytes(b"\x00\x01\xff")
    with pytest.raises(InputError, match="not a text file"):
        read_csv(tmp_path / "b.csv")


def test_write_roundtrip_atomic(tmp_path):
    t = np.linspace(0, 1, 101)
    res = Result(
        t,
        {
            "Controller.x_ref": 0.02 * (t > 0.1),
            "LoadBench.x_lvdt": 0.019 * t,
            "Servomotor.w": 300 * t,
            "Hydraulics.p_a": 36e5 * t,
            "LoadBench.F_fric": 10 + t,
        },
        channels=CHANNELS,
    )
    p = tmp_path / "out" / "result.csv"
    write_csv(p, res)
    header = p.read_text().splitlines()[0]
    # a variable without a unit is dimensionless (FMI): [1]
    assert header == "time[s],x_ref[mm],x[mm],w[rpm],p_a[bar],LoadBench.F_fric[1]"
    back = read_csv(p, channels=CHANNELS)
    for k in ("x_ref", "x", "w", "p_a"):
        assert np.allclose(back[k], res[k], rtol=1e-9, atol=1e-15)
    assert np.allclose(back["LoadBench.F_fric"], 10 + t)
    assert sorted(os.listdir(p.parent)) == ["result.csv"]  # no temporary left behind


def test_interrupted_write_leaves_old_file(tmp_path, monkeypatch):
    p = tmp_path / "r.csv"
    p.write_text("old")
    from eha_cosim.results import csvio

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(csvio, "_csv_body", boom)  # interrupted while the rows are written
    with pytest.raises(KeyboardInterrupt):
        write_csv(p, {"time": [0, 1], "x": [0, 1]})
    assert p.read_text() == "old" and os.listdir(tmp_path) == ["r.csv"]


finite = st.floats(min_value=-1e12, max_value=1e12, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(finite, finite), min_size=1, max_size=30),
    st.sampled_from(["mm", "bar", "rpm", None]),
)
def test_property_roundtrip(tmp_path_factory, rows, unit):
    t = np.cumsum(np.ones(len(rows)))
    y = np.array([r[0] for r in rows])
    d = tmp_path_factory.mktemp("rt")
    write_csv(d / "a.csv", {"time": t, "y": y}, units={"y": unit} if unit else None, precision=17)
    back = read_csv(d / "a.csv")
    assert np.allclose(back["y"], y, rtol=1e-12, atol=1e-300)


TOKENS = st.sampled_from(
    [
        "time",
        "[s]",
        "x",
        "[mm]",
        "[bar]",
        "[??]",
        ",",
        ";",
        "\n",
        "1",
        "-2",
        "0.5",
        "nan",
        "inf",
        "#",
        " ",
        "\t",
        "[",
        "]",
        "1e400",
        "p_a",
        "\ufeff",
    ]
)


@settings(max_examples=400, deadline=None)
@given(
    st.one_of(
        st.text(max_size=120), st.lists(TOKENS, max_size=40).map("".join), st.binary(max_size=60)
    )
)
def test_property_reader_only_input_error(text):
    try:
        r = parse_csv_text(text, "x.csv", ["x"])
    except InputError as e:
        assert str(e).startswith("x.csv")
        return
    assert np.all(np.diff(r.time) > 0) and np.all(np.isfinite(r["x"]))


def test_result_files(tmp_path):
    import json

    from scipy.io import loadmat

    from eha_cosim.results.files import write_result_files
    from eha_cosim.scenario import parse_scenario

    sc = parse_scenario(
        "name: c\nsystem: closed_loop\nstop_time: 2\n"
        "inputs: {Controller.x_ref: {signal: chirp, amplitude: 3 mm, f0: 0.5,"
        " f1: 10, duration: 2}}\n"
        "checks: [{metric: max, signal: LoadBench.x, max: 5 mm}]\n"
    )
    t = np.arange(0, 2, 1e-3)
    xr = sc.inputs["Controller.x_ref"](t)
    res = Result(
        t,
        {
            "Controller.x_ref": xr,
            "LoadBench.x": 0.9 * xr,
            "Servomotor.w": 100 * xr,
            "Hydraulics.p_a": 3.5e5 + 0 * t,
        },
        meta={"complete": False, "message": "diverged at 1.9 s"},
        channels=CHANNELS,
    )
    s = write_result_files(tmp_path / "out", res, sc, chirp_input="Controller.x_ref")
    out = tmp_path / "out"
    names = sorted(p.name for p in out.iterdir())
    assert names == [
        "bode.png",
        "position.png",
        "pressures.png",
        "result.csv",
        "result.mat",
        "speed.png",
        "summary.json",
    ]
    summ = json.loads((out / "summary.json").read_text())
    assert summ["complete"] is False and summ["message"] == "diverged at 1.9 s"
    assert summ["checks"][0]["passed"] and summ == json.loads(json.dumps(s, default=str))
    # a plain table: that the run is incomplete is said by summary.json alone
    assert (out / "result.csv").read_text().startswith("time[s],")
    m = loadmat(out / "result.mat")
    assert np.allclose(m["LoadBench_x"].ravel(), 0.9 * xr)


def _loaded(path):
    from scipy.io import loadmat

    return {k: v for k, v in loadmat(path).items() if not k.startswith("__")}


def _same_mat_content(a, b):
    assert a.keys() == b.keys()
    for k in a:
        x, y = a[k], b[k]
        assert x.shape == y.shape and x.dtype == y.dtype, k
        if x.dtype == object:  # cell arrays of text
            for u, v in zip(x.ravel(), y.ravel()):
                assert u.shape == v.shape and u.dtype == v.dtype and np.array_equal(u, v), k
        else:  # the doubles bit for bit
            assert np.array_equal(x.view(np.int64), y.view(np.int64)), k


def test_mat_writer_reads_back_as_scipys(tmp_path):
    """result.mat's own MATLAB 5 writer (no scipy import) gives what scipy.io.savemat
    gives: the same variables, shapes, classes, texts (an empty unit too) and doubles."""
    from eha_cosim.results.files import _mat5_bytes, write_mat

    t = np.linspace(0.0, 1.0, 7)
    res = Result(
        t,
        {
            "LoadBench.x": np.array([0.1 + 0.2, -0.0, 5e-324, 1e300, -1.5, 2.0, 3.0]),
            "Hydraulics.p_a": 3.5e5 + t,
            "Controller.mode x": t * 2,  # a name that is not MATLAB-valid
            "time": t + 1,  # clashes with the time vector: renamed
        },
        {"LoadBench.x": "m", "Hydraulics.p_a": "Pa", "Controller.mode x": "", "time": "s"},
    )
    write_mat(tmp_path / "own.mat", res)
    assert (tmp_path / "own.mat").read_bytes()[:19] == b"MATLAB 5.0 MAT-file"
    # extra variables go through scipy.io.savemat: the reference
    write_mat(tmp_path / "scipy.mat", res, extra={"marker": 1.0})
    own, ref = _loaded(tmp_path / "own.mat"), _loaded(tmp_path / "scipy.mat")
    assert ref.pop("marker").item() == 1.0
    _same_mat_content(own, ref)
    assert list(own["names"].ravel()[0]) == ["LoadBench.x"] and own["units"][2, 0].size == 0
    assert np.array_equal(own["time_2"].ravel(), t + 1)
    # what the own writer does not take goes to scipy (None): integers, matrices, non-ASCII
    assert _mat5_bytes({"a": np.arange(3)}, {}) is None
    assert _mat5_bytes({"a": np.ones((2, 2))}, {}) is None
    assert _mat5_bytes({"a": t}, {"units": ["°C"]}) is None


def test_mat_of_text_signals_is_written_by_scipy(tmp_path):
    from eha_cosim.results.files import write_mat

    t = np.arange(3.0)
    res = Result(t, {"state": np.array(["a", "bb", "c"], dtype=object), "x": t}, {"x": "m"})
    write_mat(tmp_path / "r.mat", res)
    m = _loaded(tmp_path / "r.mat")
    assert [str(c[0]) for c in m["state"].ravel()] == ["a", "bb", "c"]
    assert np.array_equal(m["x"].ravel(), t)


def test_as_result_of_master_like_object():
    from eha_cosim.results import as_result

    class R:
        time = np.array([0.0, 1.0])
        data = {"LoadBench.x": np.array([0.0, 1.0])}
        status = "diverged"
        message = "NaN in Hydraulics.p_a at t=0.5"
        failure = None
        channels = CHANNELS

    r = as_result(R())
    assert not r.complete and r["x"][1] == 1.0
