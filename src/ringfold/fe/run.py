"""Finding and running CalculiX (``ccx``), and reading its result files.

Contract: :func:`find_ccx` locates the executable (it never installs anything: the
Debian package is ``calculix-ccx``); :func:`run_ccx` writes a deck into a working
folder, runs ``ccx`` on it with a bounded number of threads and an optional timeout,
reports the step time reached through a callback while it runs, and returns a
:class:`CcxRun` record (a failed run is a record with ``ok = False`` and the solver's
last messages, not an exception). :func:`read_dat_totals` and
:func:`read_frd_displacements` parse the ``.dat`` totals and the ASCII ``.frd`` nodal
displacements. Nothing here knows about rings.
"""

from __future__ import annotations

import os
import re
import resource
import shutil
import subprocess
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = [
    "CcxNotFound",
    "CcxRun",
    "find_ccx",
    "read_dat_totals",
    "read_frd_displacements",
    "read_sta_iterations",
    "run_ccx",
]

#: Environment variable that names the ccx executable (checked before ``PATH``).
CCX_ENV = "RINGFOLD_CCX"

_INSTALL_HINT = ("install CalculiX (Debian/Ubuntu: apt-get install calculix-ccx), put 'ccx' on PATH, "
                 f"or name the executable with --ccx PATH or the {CCX_ENV} environment variable")


class CcxNotFound(FileNotFoundError):
    """The CalculiX executable could not be found."""


def find_ccx(path: str | os.PathLike | None = None) -> str:
    """Path of the CalculiX executable.

    Parameters
    ----------
    path
        An explicit executable (a path or a name looked up on ``PATH``). When omitted,
        ``$RINGFOLD_CCX`` and then ``ccx`` on ``PATH`` are tried.

    Raises
    ------
    CcxNotFound
        With the places tried and how to install CalculiX.
    """
    tried = []
    candidates = [str(path)] if path is not None else [c for c in (os.environ.get(CCX_ENV), "ccx") if c]
    for c in candidates:
        tried.append(c)
        found = shutil.which(c)
        if found:
            return found
    raise CcxNotFound(f"CalculiX executable not found (tried {', '.join(repr(t) for t in tried)}); {_INSTALL_HINT}")


@dataclass(frozen=True)
class CcxRun:
    """What a ccx run left behind.

    Attributes
    ----------
    ok : bool
        ccx exited with status 0, without a timeout and without ``*ERROR`` messages.
    returncode : int or None
        Exit status (None after a timeout).
    seconds : float
        Wall time of the run.
    folder : pathlib.Path
        Working folder holding ``<job>.inp``, ``.dat``, ``.frd``, ``.sta`` and ``<job>.log``
        (ccx's standard output).
    job : str
    message : str
        Why the run failed (ccx's ``*ERROR`` lines or the last lines of its output), or
        ``"ccx finished"``.
    timed_out : bool
    cpu_seconds : float
        CPU time (user + system) of the ccx process: unlike ``seconds``, independent of
        what else the machine runs.
    """

    ok: bool
    returncode: int | None
    seconds: float
    folder: Path
    job: str
    message: str
    timed_out: bool = False
    cpu_seconds: float = float("nan")

    def path(self, suffix: str) -> Path:
        """``folder / (job + suffix)``, e.g. ``run.path(".dat")``."""
        return self.folder / f"{self.job}{suffix}"


_STEP_TIME = re.compile(r"actual step time\s*=\s*([-+0-9.eE]+)")


def run_ccx(deck_text: str, folder: str | os.PathLike, job: str = "ring", *, ccx: str | None = None,
            threads: int = 1, timeout: float | None = None,
            progress: Callable[[float], None] | None = None) -> CcxRun:
    """Write ``deck_text`` to ``folder/job.inp`` and run ccx on it.

    Parameters
    ----------
    deck_text
        The input deck.
    folder
        Working folder (created if missing); ccx's files land there.
    job
        Job name (file stem).
    ccx
        Executable (see :func:`find_ccx`).
    threads
        Number of threads for every parallel part of ccx (``OMP_NUM_THREADS`` and the
        ``CCX_NPROC_*`` variables); default 1.
    timeout
        Seconds after which ccx is stopped (the run is then a failure with
        ``timed_out = True``); None: no limit.
    progress
        Called with the step time reached (s) after each converged increment started by
        ccx (the ``actual step time`` of its output).

    Returns
    -------
    CcxRun
    """
    exe = find_ccx(ccx)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{job}.inp").write_text(deck_text)
    env = dict(os.environ)
    n = str(int(threads))
    for var in ("OMP_NUM_THREADS", "CCX_NPROC_EQUATION_SOLVER", "CCX_NPROC_STIFFNESS", "CCX_NPROC_RESULTS"):
        env[var] = n
    log_path = folder / f"{job}.log"
    tail: deque[str] = deque(maxlen=40)
    errors: list[str] = []
    start = time.perf_counter()
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    timed_out = False
    with log_path.open("w") as log, subprocess.Popen([exe, "-i", job], cwd=folder, env=env, stdout=subprocess.PIPE,
                                                     stderr=subprocess.STDOUT, text=True, bufsize=1) as proc:
        timer = None
        if timeout is not None:
            def _kill():
                nonlocal timed_out
                timed_out = True
                proc.kill()

            timer = threading.Timer(float(timeout), _kill)
            timer.daemon = True
            timer.start()
        try:
            assert proc.stdout is not None
            for line in proc.stdout:
                log.write(line)
                tail.append(line.rstrip())
                if "*ERROR" in line:
                    errors.append(line.strip())
                if progress is not None:
                    m = _STEP_TIME.search(line)
                    if m:
                        progress(float(m.group(1)))
            proc.wait()
        finally:
            if timer is not None:
                timer.cancel()
            if proc.poll() is None:  # only on an exception while reading (e.g. KeyboardInterrupt)
                proc.kill()
                proc.wait()
    seconds = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    rc = None if timed_out else proc.returncode
    ok = (rc == 0) and not errors and not timed_out
    if timed_out:
        message = f"ccx stopped after the timeout of {timeout:g} s"
    elif errors:
        message = "; ".join(dict.fromkeys(errors))
    elif rc != 0:
        message = f"ccx exited with status {rc}: " + " | ".join(line for line in tail if line)[-500:]
    else:
        message = "ccx finished"
    return CcxRun(ok=ok, returncode=rc, seconds=seconds, folder=folder, job=job, message=message,
                  timed_out=timed_out, cpu_seconds=cpu)


_DAT_TOTAL = re.compile(r"^\s*total (internal|kinetic) energy for set (\S+) and time\s+(\S+)\s*$")


def read_dat_totals(path: str | os.PathLike) -> dict[tuple[str, str], tuple[np.ndarray, np.ndarray]]:
    """Element-total energies printed in a ``.dat`` file (``*EL PRINT, TOTALS=ONLY``).

    Returns
    -------
    dict
        ``(kind, set) -> (times, values)`` with ``kind`` ``"internal"`` (``ELSE``) or
        ``"kinetic"`` (``ELKE``), ``set`` the element set name as ccx prints it (upper
        case), times in the deck's time unit and values in its energy unit (N mm for
        ringfold decks).
    """
    out: dict[tuple[str, str], tuple[list, list]] = {}
    lines = Path(path).read_text().splitlines()
    i = 0
    while i < len(lines):
        m = _DAT_TOTAL.match(lines[i])
        if m:
            kind, name, t = m.group(1), m.group(2).upper(), float(m.group(3))
            j = i + 1
            while j < len(lines) and not lines[j].strip():
                j += 1
            try:
                value = float(lines[j].split()[0])
            except (IndexError, ValueError):  # a run stopped while writing: drop the last entry
                break
            times, values = out.setdefault((kind, name), ([], []))
            times.append(t)
            values.append(value)
            i = j
        i += 1
    return {k: (np.array(t), np.array(v)) for k, (t, v) in out.items()}


def read_sta_iterations(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """Step time and Newton iterations of every converged increment from a ``.sta`` file."""
    rows: dict[tuple[int, int], tuple[float, int]] = {}
    for line in Path(path).read_text().splitlines():
        parts = line.split()
        # STEP INC ATT ITRS TOT-TIME STEP-TIME INC-TIME; ATT may carry a flag letter ("1U");
        # a repeated increment appears again: the last row is the converged one
        if len(parts) == 7 and parts[0].isdigit() and parts[1].isdigit():
            try:
                rows[(int(parts[0]), int(parts[1]))] = (float(parts[5]), int(parts[3]))
            except ValueError:
                continue
    ordered = [rows[k] for k in sorted(rows)]
    return np.array([r[0] for r in ordered]), np.array([r[1] for r in ordered], dtype=int)


def _frd_floats(line: str, start: int, count: int, width: int = 12) -> list[float]:
    """``count`` fixed-width fields from ``start`` (ccx writes them without separators)."""
    return [float(line[start + k * width:start + (k + 1) * width]) for k in range(count)]


#: Nodes per element of the frd element types (ccx's frd.c: 4 = 20-node brick, 12 = 3-node beam...).
_FRD_ELEMENT_NODES = {1: 8, 2: 6, 3: 4, 4: 20, 5: 15, 6: 10, 7: 3, 8: 6, 9: 4, 10: 8, 11: 2, 12: 3}


class _Cursor:
    """Sequential reader of a ccx ``.frd`` file: ASCII header lines and binary records."""

    def __init__(self, data: bytes):
        self.data = data
        self.pos = 0

    def line(self) -> str | None:
        if self.pos >= len(self.data):
            return None
        end = self.data.find(b"\n", self.pos)
        end = len(self.data) if end < 0 else end
        text = self.data[self.pos:end].decode("ascii", errors="replace")
        self.pos = end + 1
        return text

    def array(self, dtype, count: int) -> np.ndarray:
        dtype = np.dtype(dtype)
        if self.pos + dtype.itemsize * count > len(self.data):
            raise EOFError("truncated .frd record")
        out = np.frombuffer(self.data, dtype=dtype, count=count, offset=self.pos)
        self.pos += dtype.itemsize * count
        return out


def read_frd_displacements(path: str | os.PathLike):
    """Reference coordinates and displacements of every node in a ``.frd`` file.

    Reads the ASCII form (``*NODE FILE``: 6 significant digits) and the binary form
    (``*NODE OUTPUT``, which ringfold's decks use: coordinates in double, results in single
    precision, about 7 digits, i.e. 3e-5 mm on a displacement of 500 mm where the ASCII
    form resolves 1e-3 mm; that resolution matters for the material frames, taken from
    section corners 0.5 mm apart).

    Returns
    -------
    ids : (m,) ndarray of int
        Node numbers as in the file (for expanded beams: the expanded nodes).
    coordinates : (m, 3) ndarray
        Reference coordinates.
    times : (k,) ndarray
        Time of each stored ``DISP`` result block.
    displacements : (k, m, 3) ndarray
        Displacements of the nodes in ``ids`` order (nodes absent from a block: NaN).
    """
    cur = _Cursor(Path(path).read_bytes())
    try:
        _read_frd_blocks(cur, state := {})
    except EOFError:  # a run stopped while writing: keep the complete blocks
        pass
    ids, coords, times, blocks = state["ids"], state["coords"], state["times"], state["blocks"]
    if not len(ids):
        raise ValueError(f"{path}: no node block found (is it a .frd file written by ccx?)")
    disp = np.array(blocks) if blocks else np.zeros((0, len(ids), 3))
    return ids, coords, np.array(times), disp


def _read_frd_blocks(cur: _Cursor, state: dict) -> None:
    """Parse the blocks of a ``.frd`` file into ``state`` (kept up to date, so that what was
    complete survives an EOFError from a file cut short by a stopped run)."""
    ids = np.zeros(0, dtype=int)
    coords = np.zeros((0, 3))
    index: dict[int, int] = {}
    times: list[float] = []
    blocks: list[np.ndarray] = []
    state.update(ids=ids, coords=coords, times=times, blocks=blocks)
    current_time = float("nan")
    while (line := cur.line()) is not None:
        if line.startswith("    2C"):  # nodes: count, then format (1 ASCII, 3 binary doubles)
            count, fmt = int(line[24:36]), int(line.split()[-1])
            if fmt == 3:
                rec = cur.array(np.dtype([("id", "<i4"), ("x", "<f8", 3)]), count)
                ids, coords = rec["id"].astype(int), rec["x"].astype(float)
                state.update(ids=ids, coords=coords)
            else:
                rows = []
                while not _ends(row := cur.line()):
                    rows.append(_parsed(cur, lambda r=row: (int(r[3:13]), _frd_floats(r, 13, 3))))
                ids = np.array([r[0] for r in rows], dtype=int)
                coords = np.array([r[1] for r in rows], dtype=float).reshape(-1, 3)
                state.update(ids=ids, coords=coords)
            index = {int(n): k for k, n in enumerate(ids)}
        elif line.startswith("    3C"):  # elements: skipped (format 1 ASCII, 2 binary)
            count, fmt = int(line[24:36]), int(line.split()[-1])
            if fmt == 2:
                for _ in range(count):
                    head = cur.array("<i4", 4)
                    cur.array("<i4", _FRD_ELEMENT_NODES[int(head[1])])
            else:
                while not _ends(cur.line()):
                    pass
        elif line.startswith("  100CL"):  # result block: time in columns 13-24, node count, format
            current_time = float(line[12:24])
            count, fmt = int(line[24:36]), int(line.split()[-1])
            name_line = cur.line()
            if name_line is None:
                raise EOFError("truncated .frd result header")
            name = name_line[5:13].strip()
            ncomp = 0
            mark = cur.pos
            while (comp := cur.line()) is not None and comp.startswith(" -5"):
                ncomp += 0 if "ALL" in comp[5:13] else 1
                mark = cur.pos
            cur.pos = mark  # the line after the last component belongs to the data
            data = np.full((len(ids), 3), np.nan)
            if fmt in (2, 3):
                rec = cur.array(np.dtype([("id", "<i4"), ("v", "<f4" if fmt == 2 else "<f8", ncomp)]), count)
                if name == "DISP":
                    data[[index[int(n)] for n in rec["id"]]] = rec["v"][:, :3]
            else:
                while not _ends(row := cur.line()):
                    if name == "DISP" and row.startswith(" -1"):
                        k, v = _parsed(cur, lambda r=row: (index[int(r[3:13])], _frd_floats(r, 13, 3)))
                        data[k] = v
            if name == "DISP":
                times.append(current_time)
                blocks.append(data)


def _parsed(cur: _Cursor, parse):
    """``parse()``; a malformed last line of the file is a truncation (EOFError), elsewhere an error."""
    try:
        return parse()
    except ValueError:
        if cur.pos >= len(cur.data):
            raise EOFError("truncated .frd line") from None
        raise


def _ends(row: str | None) -> bool:
    """End of an ASCII block (`` -3``); a truncated file ends the block too (EOFError)."""
    if row is None:
        raise EOFError("truncated .frd block")
    return row.startswith(" -3")
