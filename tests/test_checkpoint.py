"""The checkpoint file, the checkpoint folder and the crash-safe CSV files on their own
(taichi_sph.checkpoint, taichi_sph.csvlog): no simulation, no Taichi."""

import errno
import hashlib
import json
import os
import signal
import zipfile

import numpy as np
import pytest

from taichi_sph import checkpoint
from taichi_sph.checkpoint import CheckpointStore
from taichi_sph.csvlog import CsvLog
from taichi_sph.errors import CheckpointError, OutputError
from taichi_sph.signals import StopSignals

META = {"format": checkpoint.FORMAT, "format_version": checkpoint.FORMAT_VERSION, "package_version": "0.1.0",
        "time_s": 0.25, "steps": 7}


def _arrays(seed=0):
    rng = np.random.default_rng(seed)
    return {"particles/x": rng.random((5, 2)).astype(np.float32), "particles/n_active": np.array(5, np.int32),
            "clock/time_s": np.float64(0.25), "walls/loads.force": rng.random((1, 2))}


def _meta(steps, time_s=None):
    return {**META, "steps": steps, "time_s": steps * 0.01 if time_s is None else time_s}


# --- the file -------------------------------------------------------------------------------------
def test_round_trip_keeps_every_array_bit_for_bit(tmp_path):
    arrays = _arrays()
    size = checkpoint.write(tmp_path / "c.npz", arrays, META)
    assert size == (tmp_path / "c.npz").stat().st_size and not list(tmp_path.glob("*.tmp"))
    back, meta = checkpoint.read(tmp_path / "c.npz")
    assert meta == META and back.keys() == arrays.keys()
    for k in arrays:
        assert back[k].dtype == np.asarray(arrays[k]).dtype and np.array_equal(back[k], arrays[k]), k
    assert checkpoint.split(back)["particles"].keys() == {"x", "n_active"}


def test_numpy_alone_reads_it_and_checks_the_documented_sum(tmp_path):
    """The format needs nothing of this package: np.load without pickles, JSON meta, and the
    SHA-256 recipe of the module text recomputed here by hand."""
    checkpoint.write(tmp_path / "c.npz", _arrays(), META)
    with np.load(tmp_path / "c.npz", allow_pickle=False) as z:
        entries = {k: z[k] for k in z.files}
    digest = bytes(entries.pop("sha256")).decode()
    h = hashlib.sha256()
    for name in sorted(entries):
        a = entries[name]
        h.update(f"{name}\0{a.dtype.str}\0{a.shape!r}\0".encode() + a.tobytes())
    assert h.hexdigest() == digest
    assert json.loads(bytes(entries["meta"]).decode())["steps"] == 7


def _rewrite_entry(src, dst, name, change):
    """Copy the zip `src` to `dst` with entry `name` (.npy) changed by change(bytes) -> bytes
    (a valid zip with valid CRCs: only the checksum can tell)."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            zout.writestr(item, change(data) if item.filename == name else data)


def test_a_changed_value_fails_the_checksum(tmp_path):
    checkpoint.write(tmp_path / "c.npz", _arrays(), META)

    def flip_last_byte(data):
        return data[:-1] + bytes([data[-1] ^ 1])

    _rewrite_entry(tmp_path / "c.npz", tmp_path / "bad.npz", "particles/x.npy", flip_last_byte)
    with pytest.raises(CheckpointError, match=r"bad\.npz: checksum mismatch"):
        checkpoint.read(tmp_path / "bad.npz")


@pytest.mark.parametrize("keep", [0.5, 0.9, 0.0])
def test_a_truncated_file_is_refused_naming_it(tmp_path, keep):
    checkpoint.write(tmp_path / "c.npz", _arrays(), META)
    data = (tmp_path / "c.npz").read_bytes()
    (tmp_path / "t.npz").write_bytes(data[: int(keep * len(data))])
    with pytest.raises(CheckpointError, match=r"t\.npz: unreadable, truncated or corrupt"):
        checkpoint.read(tmp_path / "t.npz")


def test_other_files_are_not_checkpoints(tmp_path):
    np.savez(tmp_path / "plain.npz", x=np.zeros(3))
    with pytest.raises(CheckpointError, match="plain.npz: not a taichi-sph checkpoint"):
        checkpoint.read(tmp_path / "plain.npz")
    checkpoint.write(tmp_path / "new.npz", _arrays(), {**META, "format_version": checkpoint.FORMAT_VERSION + 1})
    with pytest.raises(CheckpointError, match="newer than this version reads"):
        checkpoint.read(tmp_path / "new.npz")
    with pytest.raises(CheckpointError, match="no such checkpoint file"):
        checkpoint.read(tmp_path / "none.npz")


def test_a_failed_write_leaves_the_old_checkpoint_and_no_temporary(tmp_path, monkeypatch):
    checkpoint.write(tmp_path / "c.npz", _arrays(0), META)
    before = (tmp_path / "c.npz").read_bytes()
    real_savez = np.savez

    def disk_full(f, **entries):  # half the file, then the disk is full
        real_savez(f, **entries)
        f.truncate(f.tell() // 2)
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(np, "savez", disk_full)
    with pytest.raises(OutputError, match=r"c\.npz: cannot write the checkpoint: No space left on device"):
        checkpoint.write(tmp_path / "c.npz", _arrays(1), META)
    assert (tmp_path / "c.npz").read_bytes() == before and not list(tmp_path.glob("*.tmp"))


def test_a_build_constant_must_match():
    """The element capacity is saved and checked: a case that builds another number of
    elements now (a changed mesh file) is refused, naming the constant."""
    state = checkpoint.FieldState(constants={"capacity": 50})
    saved = state.save()
    assert saved == {"capacity": 50}
    state.restore(saved)
    with pytest.raises(CheckpointError, match="'capacity': 49 in the checkpoint, 50 in this build"):
        state.restore({"capacity": np.int64(49)})


def test_bytes_per_element():
    """x, v, a (D each), rho, drho, p (+T, +y+) in the real type and the i32 id."""
    assert checkpoint.bytes_per_element(2, False, False, 4) == 4 * 9 + 4
    assert checkpoint.bytes_per_element(3, True, True, 8) == 8 * 14 + 4
    assert checkpoint.bytes_per_element(3, True, True, 8, history=True) == 8 * (14 + 5) + 4


# --- the folder -----------------------------------------------------------------------------------
def test_the_store_keeps_the_newest(tmp_path):
    store = CheckpointStore(tmp_path, keep=2)
    for steps in (5, 10, 100):
        store.write(_arrays(), _meta(steps), steps)
    assert [p.name for p in store.paths()] == ["checkpoint_0000000010.npz", "checkpoint_0000000100.npz"]
    path, _, meta, notes = store.newest_valid()
    assert path.name == "checkpoint_0000000100.npz" and meta["steps"] == 100 and notes == []


def test_a_corrupt_newest_checkpoint_falls_back_to_the_previous_with_a_warning(tmp_path):
    store = CheckpointStore(tmp_path, keep=3)
    for steps in (10, 20, 30):
        store.write(_arrays(), _meta(steps), steps)
    newest = store.paths()[-1]
    newest.write_bytes(newest.read_bytes()[:-100])  # truncated
    path, _, meta, notes = store.newest_valid()
    assert path.name == "checkpoint_0000000020.npz" and meta["steps"] == 20
    assert len(notes) == 1 and "checkpoint_0000000030.npz: unreadable" in notes[0]
    assert "resuming from checkpoint_0000000020.npz (t = 0.2 s, step 20)" in notes[0]
    (tmp_path / "checkpoints" / "checkpoint_0000000099.npz.tmp").write_bytes(b"half")
    store.discard_after(path)  # the resumed run writes its future again
    assert [p.name for p in store.paths()] == ["checkpoint_0000000010.npz", "checkpoint_0000000020.npz"]
    assert not list((tmp_path / "checkpoints").glob("*.tmp"))


def test_no_checkpoint_at_all(tmp_path):
    with pytest.raises(CheckpointError, match=r"no checkpoint to resume from .*checkpoints has none.*SIGTERM"):
        CheckpointStore(tmp_path).newest_valid()
    store = CheckpointStore(tmp_path)
    store.write(_arrays(), _meta(1), 1)
    store.paths()[0].write_bytes(b"garbage")
    with pytest.raises(CheckpointError, match="no usable checkpoint to resume from .*unreadable"):
        store.newest_valid()
    store.clear()
    assert store.paths() == []


# --- CSV rows -------------------------------------------------------------------------------------
def test_rows_are_on_the_disk_as_soon_as_written(tmp_path):
    log = CsvLog.create(tmp_path / "h.csv", ["time", "a"])
    log.write_row(["0", "1"])
    assert (tmp_path / "h.csv").read_text() == "time,a\n0,1\n" and log.rows == 1  # no buffer to flush
    log.close()


def test_resume_keeps_the_counted_rows_and_drops_the_rest(tmp_path):
    (tmp_path / "h.csv").write_text("time,a\n0,1\n1,2\n2,3\n3,4")  # a partial last line
    log, notes = CsvLog.resume(tmp_path / "h.csv", ["time", "a"], rows=2)
    assert notes == [] and log.rows == 2
    log.write_row(["2", "9"])
    log.close()
    assert (tmp_path / "h.csv").read_text() == "time,a\n0,1\n1,2\n2,9\n"


def test_resume_drops_a_partial_row_and_warns_about_lost_rows(tmp_path):
    (tmp_path / "h.csv").write_text("time,a\n0,1\n1,")
    log, notes = CsvLog.resume(tmp_path / "h.csv", ["time", "a"], rows=3)
    assert log.rows == 1 and "h.csv: 1 complete rows where the checkpoint counted 3" in notes[0]
    log.close()
    assert (tmp_path / "h.csv").read_text() == "time,a\n0,1\n"


def test_resume_refuses_another_header(tmp_path):
    (tmp_path / "h.csv").write_text("time,b\n0,1\n")
    with pytest.raises(CheckpointError, match=r"h\.csv: its header is not the columns of this case"):
        CsvLog.resume(tmp_path / "h.csv", ["time", "a"], rows=1)


def test_a_failed_row_is_cut_back(tmp_path, monkeypatch):
    """Disk full half-way through a row: the file ends with the last complete row."""
    log = CsvLog.create(tmp_path / "h.csv", ["time", "a"])
    log.write_row(["0", "1"])
    real_write = os.write

    def half_then_full(fd, data):
        if len(data) > 2:
            real_write(fd, data[: len(data) // 2])
            return len(data) // 2
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "write", half_then_full)
    with pytest.raises(OutputError, match=r"h\.csv: cannot write a row: No space left on device"):
        log.write_row(["0.5", "123456"])
    monkeypatch.undo()
    assert (tmp_path / "h.csv").read_text() == "time,a\n0,1\n" and log.rows == 1
    log.write_row(["1", "2"])  # space again: the file goes on whole
    log.close()
    assert (tmp_path / "h.csv").read_text() == "time,a\n0,1\n1,2\n"


# --- stop signals ---------------------------------------------------------------------------------
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_the_first_signal_is_recorded_the_second_stops_at_once(sig):
    before = {s: signal.getsignal(s) for s in (signal.SIGTERM, signal.SIGINT)}
    with StopSignals() as stop:
        os.kill(os.getpid(), sig)
        assert stop.received == sig.name
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), sig)
    assert {s: signal.getsignal(s) for s in before} == before  # the handlers are put back
