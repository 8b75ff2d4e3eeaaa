"""Reads only of regular files, writes whole and owned: trajik._files and the writers using it."""

import hashlib
import json
import os
from pathlib import Path

import numpy as np
import pytest

from trajik import _files, presets
from trajik.exceptions import InvalidInput, InvalidModel, InvalidReference
from trajik.models import chain_from_urdf
from trajik.references import Line, PathReference, SampledReference, Sinusoidal
from trajik.results.trajectory import JointTrajectory
from trajik.tracking import track

DATA = Path(__file__).resolve().parent / "data"


@pytest.fixture(scope="module")
def traj():
    arm = presets.puma560_arm()
    start = arm.fk(np.zeros(3))[:3, 3]
    ref = PathReference(Line(start, start + np.array([0.0, 0.05, -0.05])), Sinusoidal(),
                        duration=0.1)
    return track(arm, ref, q0=np.zeros(3), dt=0.01)


# -- reading ------------------------------------------------------------------------------------
def test_special_files_are_refused_before_they_are_opened(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)  # opening it for reading would block for ever
    with pytest.raises(InvalidInput, match="not a regular file"):
        _files.read_bytes(fifo, "path")
    with pytest.raises(InvalidInput, match="not a regular file"):
        _files.read_bytes("/dev/zero", "path")  # reading it would never end
    with pytest.raises(InvalidInput, match="is a directory"):
        _files.read_bytes(tmp_path, "path")
    with pytest.raises(InvalidInput, match="file not found"):
        _files.read_bytes(tmp_path / "none", "path")
    big = tmp_path / "big"
    big.write_bytes(b"x" * 2048)
    with pytest.raises(InvalidInput, match="too large"):
        _files.read_bytes(big, "path", max_bytes=1024)
    assert _files.read_bytes(big, "path", max_bytes=2048) == b"x" * 2048


def test_text_with_a_byte_order_mark_reads_as_without(tmp_path):
    p = tmp_path / "bom.csv"
    p.write_bytes("\ufeff".encode() + b"t,x\r\n0,1\r\n")
    assert _files.read_text(p, "path") == "t,x\r\n0,1\r\n"
    p.write_bytes(b"t,x\n\xff\xfe\n")
    with pytest.raises(InvalidInput, match="not UTF-8"):
        _files.read_text(p, "path")


def test_a_csv_with_a_bom_keeps_its_time_column(tmp_path):
    p = tmp_path / "ref.csv"
    rows = "\n".join(f"{0.1 * k!r},{0.01 * k * k!r}" for k in range(8))
    p.write_bytes(("\ufeff" + "t,x\n" + rows + "\n").encode())
    ref = SampledReference.from_csv(p)  # the header's first cell is 't', not '\ufefft'
    np.testing.assert_allclose(ref.sample([0.35]).x, [[0.35**2]], rtol=1e-12)  # x = t**2


def test_a_header_only_csv_and_times_too_close_are_named(tmp_path):
    p = tmp_path / "ref.csv"
    p.write_text("t,x\n")
    with pytest.raises(InvalidReference, match="ref.csv: has a header but no data rows"):
        SampledReference.from_csv(p)
    p.write_text("t,x\n0,0\n1e-300,1\n2e-300,2\n1,3\n2,4\n3,5\n")
    with pytest.raises(InvalidReference, match="line 3.*too close"):
        SampledReference.from_csv(p)


def test_urdf_text_or_file_with_a_bom(tmp_path):
    text = (DATA / "puma560.urdf").read_text()
    plain = chain_from_urdf(text)
    assert chain_from_urdf("\ufeff" + text).dof == plain.dof
    p = tmp_path / "bom.urdf"
    p.write_bytes(("\ufeff" + text).encode())
    assert chain_from_urdf(p).dof == plain.dof
    with pytest.raises(InvalidModel, match="not a regular file"):
        chain_from_urdf("/dev/zero")


# -- writing ------------------------------------------------------------------------------------
def test_an_interrupted_write_leaves_the_target_as_it_was(tmp_path):
    target = tmp_path / "trajectory.csv"
    target.write_text("the previous run\n")
    with pytest.raises(KeyboardInterrupt), _files.atomic_open(target, overwrite=True) as fh:
        fh.write("t,q1\n0.0,")
        raise KeyboardInterrupt  # Ctrl-C mid-row
    assert target.read_text() == "the previous run\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trajectory.csv"]  # no temp left


def test_writes_refuse_links_directories_and_existing_files(tmp_path, traj):
    outside = tmp_path / "outside.csv"
    outside.write_text("precious")
    out = tmp_path / "out"
    out.mkdir()
    (out / "link.csv").symlink_to(outside)
    (out / "dangling.csv").symlink_to(tmp_path / "created-through-the-link.csv")
    for name in ("link.csv", "dangling.csv"):
        with pytest.raises(InvalidInput, match="symbolic link"):
            traj.to_csv(out / name, overwrite=True)
    assert outside.read_text() == "precious"
    assert not (tmp_path / "created-through-the-link.csv").exists()
    with pytest.raises(InvalidInput, match="is a directory"):
        traj.to_csv(out, overwrite=True)
    with pytest.raises(InvalidInput, match="below .*which is a file"):
        traj.to_csv(outside / "x.csv")


@pytest.mark.parametrize("write", [
    lambda traj, p: traj.to_csv(p, overwrite="no"),
    lambda traj, p: traj.to_npz(p, overwrite="false"),
    lambda traj, p: traj.write_summary(p, overwrite=0),
])
def test_a_truthy_overwrite_is_no_yes(tmp_path, traj, write):
    # overwrite="no" is a non-empty string: taken for True it replaced the file
    keep = tmp_path / "mine.dat"
    keep.write_text("keep me")
    with pytest.raises(InvalidInput, match=r"^overwrite: must be True or False, not "):
        write(traj, keep)
    assert keep.read_text() == "keep me"


def test_a_run_directory_claim_wants_a_real_overwrite_flag(tmp_path):
    (tmp_path / "old.txt").write_text("keep me")
    with pytest.raises(InvalidInput, match=r"^overwrite: must be True or False, not a string"):
        _files.claim_directory(tmp_path, ["old.txt"], overwrite="no", field="--out")
    assert (tmp_path / "old.txt").read_text() == "keep me"


def test_csv_degrees_is_a_bool(tmp_path, traj):
    with pytest.raises(InvalidInput, match=r"^degrees: must be True or False, not a string"):
        traj.to_csv(tmp_path / "t.csv", degrees="yes")
    assert not (tmp_path / "t.csv").exists()


def test_to_npz_checks_and_returns_the_file_it_writes(tmp_path, traj):
    written = traj.to_npz(tmp_path / "run")
    assert written == tmp_path / "run.npz" and written.is_file()
    with pytest.raises(InvalidInput, match="exists"):
        traj.to_npz(tmp_path / "run")  # the check looks at run.npz, not at run
    back = JointTrajectory.from_npz(written)
    np.testing.assert_array_equal(back.q, traj.q)


@pytest.mark.parametrize("cut", [0, 10, 200, -1])
def test_a_damaged_npz_is_a_named_error(tmp_path, traj, cut):
    p = traj.to_npz(tmp_path / "t.npz")
    data = p.read_bytes()
    middle = len(data) // 2  # inside the compressed arrays: the CRC or zlib refuses it
    p.write_bytes(data[:cut] if cut >= 0 else
                  data[:middle] + bytes([data[middle] ^ 0xFF]) + data[middle + 1:])
    with pytest.raises(InvalidInput, match="^path: is not a trajectory .npz written by trajik"):
        JointTrajectory.from_npz(p)


def test_the_manifest_lists_what_was_written_with_sizes_and_hashes(tmp_path, traj):
    files = [traj.to_csv(tmp_path / "trajectory.csv"), traj.to_npz(tmp_path / "trajectory")]
    _files.write_manifest(tmp_path, files)
    listed = json.loads((tmp_path / _files.MANIFEST).read_text())["files"]
    for f in files:
        assert listed[f.name] == {"bytes": f.stat().st_size,
                                  "sha256": hashlib.sha256(f.read_bytes()).hexdigest()}
    assert _files.verify(tmp_path, "trajectory.npz") == tmp_path / "trajectory.npz"
    (tmp_path / "trajectory.npz").write_bytes(b"changed")
    with pytest.raises(InvalidInput, match="changed or damaged"):
        _files.verify(tmp_path, "trajectory.npz")


def test_claiming_a_directory_removes_only_what_trajik_wrote(tmp_path, traj):
    d = tmp_path / "run"
    d.mkdir()
    files = [traj.to_csv(d / "trajectory.csv"), traj.to_npz(d / "trajectory.npz")]
    _files.write_manifest(d, files)
    (d / "notes.txt").write_text("mine")
    with pytest.raises(InvalidInput, match="exists and is not empty"):
        _files.claim_directory(d, ["trajectory.csv"], overwrite=False, field="--out")
    with pytest.raises(InvalidInput, match="notes.txt, which trajik did not write"):
        _files.claim_directory(d, ["notes.txt"], overwrite=True, field="--out")
    assert sorted(p.name for p in d.iterdir()) == sorted(
        ["trajectory.csv", "trajectory.npz", "notes.txt", _files.MANIFEST])  # nothing removed
    _files.claim_directory(d, ["trajectory.csv"], overwrite=True, field="--out")
    # the stale npz of the earlier run is gone with its manifest; the user's file stays
    assert sorted(p.name for p in d.iterdir()) == ["notes.txt"]
    with pytest.raises(InvalidInput, match="is a file"):
        _files.claim_directory(d / "notes.txt", [], overwrite=True, field="--out")
    with pytest.raises(InvalidInput, match="is below .*a file"):
        _files.claim_directory(d / "notes.txt" / "sub", [], overwrite=True, field="--out")
