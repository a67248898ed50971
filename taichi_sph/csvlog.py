"""Append-only CSV files that lose no row a killed process reported written.

Each row goes to the file in one unbuffered ``os.write`` of the whole line (nothing waits in
a buffer, so a killed process loses no row it reported written, and no row is split by a
buffer boundary); a write that fails part-way (disk full, file-size limit) is cut back to
the last complete row before the error is raised.  A run that resumes from a checkpoint
reopens each file with :meth:`CsvLog.resume`, which keeps the header and the rows the
checkpoint counted and drops anything after them (rows of the lost future, a partial line).
"""

from __future__ import annotations

import os
from pathlib import Path

from .errors import CheckpointError, OutputError


def _fail(path: Path, exc: OSError, what: str) -> OutputError:
    return OutputError(f"{path}: cannot {what}: {exc.strerror or exc}")


class CsvLog:
    """One CSV file: a header row, then rows appended by :meth:`write_row`; :attr:`rows` counts them."""

    def __init__(self, path, columns: list[str], fd: int, rows: int):
        self.path = Path(path)
        self.columns = list(columns)
        self._fd = fd
        self.rows = rows

    @classmethod
    def create(cls, path, columns: list[str]) -> "CsvLog":
        """A new file (an old one is replaced) with the header row."""
        path = Path(path)
        try:
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        except OSError as exc:
            raise _fail(path, exc, "create the file") from None
        log = cls(path, columns, fd, 0)
        log._append(",".join(columns) + "\n")
        return log

    @classmethod
    def resume(cls, path, columns: list[str], rows: int) -> tuple["CsvLog", list[str]]:
        """(log, warnings): the file cut to its header and first `rows` complete rows.

        CheckpointError when the file is missing or its header is not `columns` (another
        case wrote it); a warning when it holds fewer complete rows than `rows` (lost to a
        crash of the machine before they reached the disk)."""
        path = Path(path)
        header = ",".join(columns) + "\n"
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise CheckpointError(f"{path}: cannot resume it: {exc.strerror or exc}") from None
        if not data.startswith(header.encode()):
            raise CheckpointError(f"{path}: its header is not the columns of this case (expected "
                                  f"{header.strip()!r}); not the file the checkpoint counted rows of")
        keep = len(header)
        found = 0
        while found < rows:
            end = data.find(b"\n", keep)
            if end < 0:
                break  # the rest is a partial line
            keep, found = end + 1, found + 1
        notes = [] if found == rows else [f"{path}: {found} complete rows where the checkpoint counted {rows}; "
                                          f"continuing after row {found}"]
        try:
            fd = os.open(path, os.O_WRONLY)
            os.ftruncate(fd, keep)
            os.lseek(fd, keep, os.SEEK_SET)
        except OSError as exc:
            raise _fail(path, exc, "resume the file") from None
        return cls(path, columns, fd, found), notes

    def write_row(self, values: list[str]) -> None:
        """Append one row (strings, already formatted) as one write of the whole line."""
        self._append(",".join(values) + "\n")
        self.rows += 1

    def _append(self, line: str) -> None:
        data = line.encode()
        start = os.lseek(self._fd, 0, os.SEEK_CUR)
        try:
            done = 0
            while done < len(data):  # a regular file takes the line in one write; a short one goes on
                done += os.write(self._fd, data[done:])
        except OSError as exc:
            try:
                os.ftruncate(self._fd, start)  # no partial row stays behind
                os.lseek(self._fd, start, os.SEEK_SET)
            except OSError:
                pass
            raise _fail(self.path, exc, "write a row") from None

    def sync(self) -> None:
        """Force the rows to the disk (before a checkpoint counts them)."""
        try:
            os.fsync(self._fd)
        except OSError as exc:
            raise _fail(self.path, exc, "flush the file") from None

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1
