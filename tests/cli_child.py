"""`python tests/cli_child.py ARGS...`: the taichi-sph command for the subprocess tests of
tests/test_resume_cli.py, with optional faults from the environment.

``FILE_SIZE_LIMIT=bytes``: after the first frame (when every kernel is compiled, so that
Taichi's cache is not what hits the limit) no file may grow past `bytes` (RLIMIT_FSIZE, with
SIGXFSZ ignored: the write fails with EFBIG, as on a full disk); lifted again when the
command returns, for Taichi's cache at exit.

``KILL_AT=what:n`` makes the process SIGKILL itself half-way through its n-th write of that
kind, leaving what a kill at that instant leaves:

- ``frame``: half of a frame's temporary ``frames/frame_NNNNNN.vtp.tmp``;
- ``row``: half of a CSV row (``probes.csv``, ``walls.csv``, ``wall_poses.csv``);
- ``checkpoint``: half of a checkpoint's temporary ``.npz.tmp``.

The package itself has no such hooks: they are patched in here.
"""

import os
import resource
import signal
import sys
from pathlib import Path


def _die():
    os.kill(os.getpid(), signal.SIGKILL)


def install(what: str, n: int) -> None:
    from taichi_sph import checkpoint, csvlog, output

    count = {"n": 0}

    def due() -> bool:
        count["n"] += 1
        return count["n"] == n

    if what == "frame":
        real = output.atomic_write

        def atomic_write(path, data):
            if Path(path).parent.name == "frames" and due():
                Path(str(path) + ".tmp").write_bytes(data[: len(data) // 2])
                _die()
            real(path, data)

        output.atomic_write = atomic_write
    elif what == "row":
        real_append = csvlog.CsvLog._append

        def _append(self, line):
            if self.rows > 0 and due():  # a data row, not a header
                os.write(self._fd, line.encode()[: len(line) // 2])
                _die()
            real_append(self, line)

        csvlog.CsvLog._append = _append
    elif what == "checkpoint":
        real_write = checkpoint.write

        def write(path, arrays, meta):
            if due():
                full = Path(str(path) + ".full")
                real_write(full, arrays, meta)
                Path(str(path) + ".tmp").write_bytes(full.read_bytes()[: full.stat().st_size // 2])
                full.unlink()
                _die()
            return real_write(path, arrays, meta)

        checkpoint.write = write
    else:
        raise SystemExit(f"KILL_AT: unknown kind {what!r}")


def limit_file_size(nbytes: int) -> None:
    from taichi_sph import output

    real = output.RunRecorder.write_frame

    def write_frame(self, sim, extra=None):
        real(self, sim, extra)
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, resource.getrlimit(resource.RLIMIT_FSIZE)[1]))

    output.RunRecorder.write_frame = write_frame


if __name__ == "__main__":
    fault = os.environ.get("KILL_AT")
    if fault:
        kind, _, number = fault.partition(":")
        install(kind, int(number))
    if os.environ.get("FILE_SIZE_LIMIT"):
        limit_file_size(int(os.environ["FILE_SIZE_LIMIT"]))
    from taichi_sph.cli import main

    code = main(sys.argv[1:])
    hard = resource.getrlimit(resource.RLIMIT_FSIZE)[1]
    resource.setrlimit(resource.RLIMIT_FSIZE, (hard, hard))
    sys.exit(code)
