import numpy as np
import pytest

from trajik.exceptions import InvalidReference
from trajik.references import SampledReference

T_FINE = np.linspace(0.0, 2 * np.pi, 2001)
TRUTH = [np.sin(T_FINE), np.cos(T_FINE), -np.sin(T_FINE), -np.cos(T_FINE)]


def test_quintic_spline_reproduces_sin_and_its_derivatives():
    t = np.linspace(0.0, 2 * np.pi, 100)  # step 0.063 s
    ref = SampledReference.from_arrays(t, np.sin(t))
    s = ref.sample(T_FINE)
    # Spline error O(h^(6-k)) for the k-th derivative, worst at the (not-a-knot) ends.
    for k, (got, want, tol) in enumerate(zip(s[1:], TRUTH, [1e-9, 1e-7, 1e-5, 1e-4], strict=True)):
        assert np.max(np.abs(got[:, 0] - want)) < tol, f"derivative {k}"
    assert ref.dim == 1 and ref.degree == 5
    assert (ref.t_start, ref.t_end) == (0.0, 2 * np.pi)


def test_interpolates_the_nodes_and_holds_outside():
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.05, 0.2, 30))
    x = rng.normal(size=(30, 2))
    ref = SampledReference.from_arrays(t, x)
    np.testing.assert_allclose(ref.sample(t).x, x, atol=1e-12)
    s = ref.sample([t[0] - 1.0, t[-1] + 1.0])
    np.testing.assert_allclose(s.x, x[[0, -1]], atol=1e-12)
    for arr in (s.xd, s.xdd, s.xddd):
        np.testing.assert_array_equal(arr, 0.0)


def test_smoothing_spline_filters_noise():
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 2 * np.pi, 200)
    noisy = np.sin(t) + 0.01 * rng.normal(size=t.size)
    rms = lambda a, b: float(np.sqrt(np.mean((a[:, 0] - b) ** 2)))  # noqa: E731
    smooth = SampledReference.from_arrays(t, noisy, smoothing=1e-2).sample(T_FINE)
    raw = SampledReference.from_arrays(t, noisy).sample(T_FINE)
    assert rms(smooth.x, TRUTH[0]) < 0.005  # below the noise (0.01)
    assert rms(smooth.xd, TRUTH[1]) < 0.05 < rms(raw.xd, TRUTH[1])
    assert rms(smooth.xdd, TRUTH[2]) < 0.3


def test_smoothing_spline_is_cubic_with_piecewise_constant_jerk():
    t = np.linspace(0.0, 1.0, 11)
    ref = SampledReference.from_arrays(t, np.column_stack([t**4, np.cos(t)]), smoothing=1e-6)
    assert ref.degree == 3 and ref.dim == 2
    inside = ref.sample(np.linspace(0.31, 0.39, 5)).xddd  # between two knots
    np.testing.assert_allclose(inside, np.broadcast_to(inside[0], inside.shape), atol=1e-9)


def test_csv_round_trip(tmp_path):
    t = np.linspace(0.0, 1.0, 21)
    data = np.column_stack([t, np.sin(t), np.cos(3 * t), t**2])
    path = tmp_path / "ref.csv"
    np.savetxt(path, data, delimiter=",", header="time, y1, y2, y3", comments="")
    ref = SampledReference.from_csv(path, time_column="time")
    assert ref.names == ("y1", "y2", "y3")
    np.testing.assert_allclose(ref.t, t)
    np.testing.assert_allclose(ref.sample(t).x, data[:, 1:], atol=1e-12)
    picked = SampledReference.from_csv(str(path), time_column="time", columns=["y3", "y1"])
    np.testing.assert_allclose(picked.sample(t).x, data[:, [3, 1]], atol=1e-12)
    smooth = SampledReference.from_csv(path, time_column="time", smoothing=1e-6)
    assert smooth.degree == 3


def _write(tmp_path, text, name="bad.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


GOOD_ROWS = "".join(f"{0.1 * i},{i}\n" for i in range(8))
TAIL = "".join(f"{0.1 * i},{i}\n" for i in range(3, 8))  # rows after the first three


@pytest.mark.parametrize(
    ("text", "kwargs", "fragments"),
    [
        ("t,x\n" + GOOD_ROWS, {"time_column": "time"}, ["time_column", "'time'", "['t', 'x']"]),
        ("t,x\n" + GOOD_ROWS, {"columns": ["x", "z"]}, ["columns", "'z'", "['t', 'x']"]),
        ("t,x\n0,1\n0.1,2\n0.2,abc\n" + TAIL, {}, ["line 4", "'x'", "abc"]),
        ("t,x\n0,1\n0.1,\n0.2,3\n" + TAIL, {}, ["line 3", "'x'", "not a number"]),
        ("t,x\n0,1\n0.1,nan\n0.2,3\n" + TAIL, {}, ["line 3", "'x'", "finite"]),
        (
            "t,x\n0,1\n0.1,2\n0.1,3\n0.3,3\n0.4,4\n0.5,5\n0.6,6\n",
            {},
            ["line 4", "'t'", "duplicate"],
        ),
        (
            "t,x\n0,1\n0.2,2\n0.1,3\n0.3,3\n0.4,4\n0.5,5\n0.6,6\n",
            {},
            ["line 4", "'t'", "backwards"],
        ),
        ("t,x\n0,1\n0.1,2,3\n", {}, ["line 3", "cells"]),
        ("t,x\n0,1\n0.1,2\n0.2,3\n", {}, ["too few", ">= 6"]),
        ("t,t\n0,1\n", {}, ["header", "duplicate"]),
        ("\n\n", {}, ["empty"]),
        ("t\n" + "".join(f"{i}\n" for i in range(8)), {}, ["no value columns"]),
        ("t;x\n" + GOOD_ROWS.replace(",", ";"), {},
         ["time_column", "separated by ';', not by commas", "comma-separated"]),
        ("t\tx\n" + GOOD_ROWS.replace(",", "\t"), {}, ["separated by '\\t'"]),
        ("t,x,y\n" + "".join(f"{0.1 * i},{i},{i}\n" for i in range(8)), {"columns": "xy"},
         ["columns: must be a list of column names, not one string", "['xy']"]),
    ],
)
def test_bad_csv(tmp_path, text, kwargs, fragments):
    with pytest.raises(InvalidReference) as info:
        SampledReference.from_csv(_write(tmp_path, text), **kwargs)
    message = str(info.value)
    for fragment in fragments:
        assert fragment in message, message


def test_missing_csv_file(tmp_path):
    with pytest.raises(InvalidReference, match="file not found"):
        SampledReference.from_csv(tmp_path / "nope.csv")


T8 = np.linspace(0.0, 1.0, 8)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"t": T8, "x": np.ones(7)}, "x"),
        ({"t": T8, "x": np.ones((8, 2, 2))}, "x"),
        ({"t": T8, "x": [[1, 2], [3]] * 4}, "x"),
        ({"t": T8, "x": np.where(T8 > 0.5, np.nan, 1.0)}, "x"),
        ({"t": T8[::-1], "x": np.ones(8)}, "t[1]"),
        ({"t": np.r_[T8[:4], T8[3], T8[5:]], "x": np.ones(8)}, "t[4]"),
        ({"t": np.ones((8, 1)), "x": np.ones(8)}, "t"),
        ({"t": T8[:5], "x": np.ones(5)}, "t"),
        ({"t": T8, "x": np.ones(8), "degree": 2}, "degree"),
        ({"t": T8, "x": np.ones(8), "degree": 4.0}, "degree"),
        ({"t": T8, "x": np.ones(8), "smoothing": 1e-3, "degree": 5}, "degree"),
        ({"t": T8, "x": np.ones(8), "smoothing": -1.0}, "smoothing"),
        ({"t": T8, "x": np.ones(8), "smoothing": "lots"}, "smoothing"),
    ],
)
def test_bad_arrays(kwargs, field):
    with pytest.raises(InvalidReference) as info:
        SampledReference.from_arrays(**kwargs)
    assert str(info.value).startswith(field)


def test_bad_sample_times():
    ref = SampledReference.from_arrays(T8, T8**2)
    with pytest.raises(InvalidReference, match=r"^t\[2\]"):
        ref.sample([0.0, 0.5, np.nan])


def test_csv_columns_in_degrees_are_read_in_radians(tmp_path):
    t = np.linspace(0.0, 2.0, 41)
    rows = ["t,px,angle"] + [f"{ti:.17g},{0.1 * ti:.17g},{30.0 * np.sin(ti):.17g}" for ti in t]
    (tmp_path / "a.csv").write_text("\n".join(rows) + "\n")
    ref = SampledReference.from_csv(tmp_path / "a.csv", degrees=[False, True])
    s = ref.sample(np.array([0.5, 1.5]))
    np.testing.assert_allclose(s.x[:, 1], np.deg2rad(30.0 * np.sin([0.5, 1.5])), atol=1e-8)
    np.testing.assert_allclose(s.xd[:, 1], np.deg2rad(30.0 * np.cos([0.5, 1.5])), atol=1e-6)
    np.testing.assert_allclose(s.x[:, 0], [0.05, 0.15], atol=1e-12)
    every = SampledReference.from_csv(tmp_path / "a.csv", degrees=True)
    np.testing.assert_allclose(every.sample(np.array([1.0])).x[0, 0], np.deg2rad(0.1),
                               atol=1e-12)
    with pytest.raises(InvalidReference, match="degrees: needs one flag per value column"):
        SampledReference.from_csv(tmp_path / "a.csv", degrees=[True])


# -- Parquet (the `parquet` extra) ----------------------------------------------------------------
def _parquet(path, columns):
    pa = pytest.importorskip("pyarrow", reason='needs pyarrow: pip install "trajik[parquet]"')
    import pyarrow.parquet as pq

    pq.write_table(pa.table(columns), path)
    return path


@pytest.mark.parquet
def test_parquet_gives_the_same_spline_as_the_csv_of_the_same_samples(tmp_path):
    rng = np.random.default_rng(7)
    t = np.cumsum(rng.uniform(0.05, 0.1, 25))
    x = rng.normal(size=(25, 2))
    deg = rng.uniform(-90, 90, 25)
    table = np.column_stack([t, x, deg])
    rows = "\n".join(",".join(f"{v:.17g}" for v in row) for row in table)
    (tmp_path / "s.csv").write_text("time,a,b,yaw\n" + rows + "\n")
    pq_file = _parquet(tmp_path / "s.parquet", {"time": t, "a": x[:, 0], "b": x[:, 1], "yaw": deg})
    kwargs = dict(time_column="time", columns=["b", "yaw"], degrees=[False, True])
    from_csv = SampledReference.from_csv(tmp_path / "s.csv", **kwargs)
    from_pq = SampledReference.from_parquet(pq_file, **kwargs)
    probe = np.linspace(t[0], t[-1], 97)
    for got, want in zip(from_pq.sample(probe)[1:], from_csv.sample(probe)[1:], strict=True):
        np.testing.assert_array_equal(got, want)
    np.testing.assert_allclose(from_pq.x[:, 1], np.deg2rad(deg), rtol=1e-15)
    assert from_pq.names == ("b", "yaw")


NUMERIC = "integer or floating-point values (times as seconds, not timestamps)"


@pytest.mark.parquet
@pytest.mark.parametrize("columns, expected", [
    ({"t": [0.0, 0.1, 0.1, 0.3, 0.4, 0.5, 0.6], "x": [0.0] * 7},
     "s.parquet: row 3, column 't': duplicate time (got 0.1; expected > 0.1 (row 2))"),
    ({"t": [0.0, 0.1, 0.2, 0.3, 0.4, 0.5], "x": [0.0, 1.0, float("nan"), 0.0, 0.0, 0.0]},
     "s.parquet: row 3, column 'x': must be finite (got nan)"),
    ({"t": [0.0, 0.1, 0.2, 0.3, 0.4, 0.5], "x": ["a", "b", "c", "d", "e", "f"]},
     f"s.parquet: column 'x': not numeric (got 'string'; expected {NUMERIC})"),
    # these were read as numbers: "0.5" as 0.5, True as 1, a timestamp as its count of ms
    ({"t": [0.0, 0.1, 0.2, 0.3, 0.4, 0.5], "x": ["0", "1", "2", "3", "4", "5"]},
     f"s.parquet: column 'x': not numeric (got 'string'; expected {NUMERIC})"),
    ({"t": [0.0, 0.1, 0.2, 0.3, 0.4, 0.5], "x": [True, False] * 3},
     f"s.parquet: column 'x': not numeric (got 'bool'; expected {NUMERIC})"),
    ({"t": np.arange(6).astype("datetime64[ms]"), "x": [0.0] * 6},
     f"s.parquet: column 't': not numeric (got 'timestamp[ms]'; expected {NUMERIC})"),
    ({"time": [0.0, 0.1, 0.2, 0.3, 0.4, 0.5], "x": [0.0] * 6},
     "s.parquet: time_column: not in the header (got 't'; expected one of ['time', 'x'])"),
])
def test_bad_parquet_names_the_row_and_column(tmp_path, columns, expected):
    path = _parquet(tmp_path / "s.parquet", columns)
    with pytest.raises(InvalidReference) as info:
        SampledReference.from_parquet(path)
    assert str(info.value) == expected


@pytest.mark.parquet
def test_a_file_that_is_not_parquet_says_so(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # (relative names: a long path is shortened in the message)
    whole = _parquet(tmp_path / "s.parquet", {"t": [0.0, 0.1, 0.2, 0.3], "x": [0.0] * 4})
    (tmp_path / "cut.parquet").write_bytes(whole.read_bytes()[:-10])
    (tmp_path / "csv.parquet").write_text("t,x\n0,1\n0.1,2\n")
    for name in ("cut.parquet", "csv.parquet"):
        with pytest.raises(InvalidReference) as info:  # (was pyarrow's "... '<Buffer>': ...")
            SampledReference.from_parquet(name)
        assert str(info.value) == (
            f"path: is not a Parquet file (cut short, or of another format) (got "
            f"'{name}'; expected a whole .parquet file, or a CSV file named .csv)")


def test_parquet_without_pyarrow_says_which_extra(tmp_path, monkeypatch):
    import builtins

    real_import = builtins.__import__

    def no_pyarrow(name, *args, **kwargs):
        if name.startswith("pyarrow"):
            raise ImportError(name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pyarrow)
    with pytest.raises(InvalidReference, match=r'needs pyarrow .*pip install "trajik\[parquet\]"'):
        SampledReference.from_parquet(tmp_path / "s.parquet")
