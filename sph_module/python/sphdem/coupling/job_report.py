"""What to tell a user when a coupled job ends badly: which program died (from mpirun's own report), and
where the results end. A result file the liquid side could not close (it was killed, or mpirun killed it
when its peer died) is closed here with status 'interrupted' and a message saying what happened, so
every reader (sphdem.liquid.output, the plots, ParaView) sees a finished file, not one still 'running'."""
from __future__ import annotations

import json
import re
import signal
import sys
from pathlib import Path

import h5py

from sphdem.coupling.jobs import run_job_keeping_tail

# Open MPI 4.1: "mpirun noticed that process rank 0 with PID 123 on node x exited on signal 9 (Killed)."
# and, for a non-zero exit: "... process rank 1 with PID 123 on node x exited with status 3" or the
# "Process name: [[...],0]  Exit code: 3" block.
_SIGNAL_RE = re.compile(r"process rank (\d+) with PID (\d+) on node \S+ exited on signal (\d+)")
_STATUS_RE = re.compile(r"process rank (\d+) with PID (\d+) on node \S+ exited with status (\d+)|"
                        r"Process name:\s+\[\[\d+,\d+\],(\d+)\]\s+Exit code:\s+(\d+)")


def describe_rank(rank: int, dem: str = "YADE") -> str:
    return f"{dem} (MPI rank 0)" if rank == 0 else f"the liquid side (MPI rank {rank})"


def who_died(output: str, dem: str = "YADE") -> str:
    """The first death mpirun reported in `output`, in words; '' when it reported none."""
    m = _SIGNAL_RE.search(output)
    if m:
        rank, sig = int(m.group(1)), int(m.group(3))
        try:
            name = signal.Signals(sig).name
        except ValueError:
            name = "unknown signal"
        return f"{describe_rank(rank, dem)} was killed by signal {sig} ({name})"
    m = _STATUS_RE.search(output)
    if m:
        rank, code = (int(m.group(1)), int(m.group(3))) if m.group(1) else (int(m.group(4)), int(m.group(5)))
        return f"{describe_rank(rank, dem)} exited with code {code}"
    return ""


def where_results_end(f: h5py.File) -> str:
    parts = []
    series = f.get("series/time")
    if series is not None and series.shape[0]:
        dem_dt = json.loads(f.attrs.get("scene", "{}")).get("dem", {}).get("dt")
        step = f", DEM step {round(series[-1] / dem_dt)}" if dem_dt else ""
        parts.append(f"series to t = {series[-1]:.6g} s ({series.shape[0]} samples{step})")
    snaps = f.get("snapshots")
    if snaps is not None and len(snaps):
        last = snaps[sorted(snaps)[-1]].attrs["time"]
        parts.append(f"{len(snaps)} liquid snapshot(s), the last at t = {last:.6g} s")
    frames = f.get("mixer/time")
    if frames is not None and frames.shape[0]:
        parts.append(f"{frames.shape[0]} mixer frame(s), the last at t = {frames[-1]:.6g} s")
    return "; ".join(parts) if parts else "nothing recorded"


def report_failed_job(exit_code: int, output: str, result: Path, dem: str = "YADE") -> str:
    """Closes an unclosed result file with status 'interrupted' and returns the message for the user:
    what died (as mpirun saw it), and where the results in `result` end."""
    death = who_died(output, dem) or f"the coupled job ended with exit code {exit_code}"
    result = Path(result)
    if not result.exists():
        return f"{death}; no result file was written ({result})"
    try:
        with h5py.File(result, "a") as f:
            status = str(f.attrs.get("status", ""))
            where = where_results_end(f)
            if status == "running":  # the liquid side never closed it
                f.attrs["status"] = "interrupted"
                f.attrs["message"] = f"{death}; results end here: {where}"
                status = "interrupted"
    except OSError as err:
        return f"{death}; the result file {result} cannot be read ({err}): its data is lost"
    if status == "interrupted":
        from sphdem.liquid.xdmf import write_xdmf
        write_xdmf(result)  # what a finished run has beside it
    return f"{death}; the results in {result} end there: {where} (status '{status}')"


def run_coupled_job(cmd: list[str], env: dict, cwd, timeout_s: float | None, result: Path) -> int:
    """Runs a YADE-coupled MPI job with its output on ours; when it ends badly (or at the timeout, exit
    124) says what died and where the results in `result` end (report_failed_job). Returns the exit code."""
    print("[sphdem] " + " ".join(cmd), flush=True)
    rc, tail = run_job_keeping_tail(cmd, env=env, cwd=cwd, timeout_s=timeout_s)
    if rc is None:  # mpirun, YADE and the fluid program were all stopped
        print(f"[sphdem] coupled run killed after {timeout_s} s: {report_failed_job(124, '', result)}",
              file=sys.stderr, flush=True)
        return 124
    if rc != 0:
        print(f"[sphdem] coupled run failed: {report_failed_job(rc, tail, result)}", file=sys.stderr, flush=True)
    return rc
