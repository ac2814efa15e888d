"""Run a YADE script coupled to a fluid program: one MPMD mpirun job, YADE = rank 0.

    mpirun --bind-to none -x OMP_WAIT_POLICY=PASSIVE -x PYTHONUNBUFFERED=1 \
        -n 1 yade -j1 -n -x <script> <args> : -n 1 <fluid program> <args>

Plain Python (no yade needed). ``run_coupled`` returns a ``RunResult`` or raises
``CoupledRunError`` / ``CoupledRunTimeout`` with the relevant part of the output.
"""
import os
import re
import shutil
import subprocess
import time

# The job machinery is backend-neutral (sphdem/coupling/jobs.py); its errors are handed on for the callers
# of run_coupled.
from sphdem.coupling.jobs import (CoupledRunError, CoupledRunTimeout, RunResult, explain_failure,  # noqa: F401
                                  kill_job, mpi_env)

__all__ = ["build_command", "run_coupled", "parse_summary", "RunResult", "CoupledRunError", "CoupledRunTimeout"]


def build_command(yade_script, fluid_cmd, yade_args=(), *, yade="yade", yade_threads=1,
                  fluid_ranks=1, mpirun="mpirun", mpirun_args=(), export=None):
    """The MPMD command line as a list. ``fluid_cmd``: program and its arguments (list or str
    program). ``export``: extra NAME=VALUE exported to all ranks with -x."""
    if isinstance(fluid_cmd, (str, os.PathLike)):
        fluid_cmd = [fluid_cmd]
    fluid_cmd = [str(a) for a in fluid_cmd]
    if not fluid_cmd:
        raise ValueError("fluid_cmd is empty")
    if int(fluid_ranks) < 1 or int(yade_threads) < 1:
        raise ValueError("fluid_ranks and yade_threads must be >= 1")
    exports = {"OMP_WAIT_POLICY": "PASSIVE", "PYTHONUNBUFFERED": "1"}
    exports.update(export or {})
    cmd = [str(mpirun), "--bind-to", "none"]
    for k, v in exports.items():
        cmd += ["-x", "%s=%s" % (k, v)]
    cmd += [str(a) for a in mpirun_args]
    cmd += ["-n", "1", str(yade), "-j%d" % int(yade_threads), "-n", "-x", str(yade_script)]
    cmd += [str(a) for a in yade_args]
    cmd += [":", "-n", str(int(fluid_ranks))] + fluid_cmd
    return cmd


def run_coupled(yade_script, fluid_cmd, yade_args=(), *, timeout_s=300.0, check=True, cwd=None,
                env=None, yade="yade", mpirun="mpirun", **command_kw):
    """Run the coupled job and wait for it (at most ``timeout_s`` wall-clock seconds).

    Returns a RunResult. With ``check`` a non-zero exit raises CoupledRunError; a timeout always
    raises CoupledRunTimeout (after killing the job's process group)."""
    if not os.path.isfile(str(yade_script)):
        raise FileNotFoundError("YADE script not found: %s" % yade_script)
    for prog, what in ((yade, "yade"), (mpirun, "mpirun")):
        if shutil.which(str(prog)) is None:
            raise FileNotFoundError("%s executable not found: %r (install yade / openmpi-bin)"
                                    % (what, prog))
    prog = fluid_cmd if isinstance(fluid_cmd, (str, os.PathLike)) else list(fluid_cmd)[0]
    if shutil.which(str(prog)) is None:
        raise FileNotFoundError("fluid program not found or not executable: %s" % prog)
    cmd = build_command(yade_script, fluid_cmd, yade_args, yade=yade, mpirun=mpirun,
                        **command_kw)
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, cwd=cwd, env=mpi_env(env), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    timed_out, killed = False, []
    try:
        out, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        timed_out = True
        out, err, killed = kill_job(proc)
    result = RunResult(cmd, proc.returncode, out or "", err or "", time.monotonic() - t0,
                       timed_out, {"killed_pids": killed} if timed_out else {})
    if timed_out:
        raise CoupledRunTimeout(explain_failure(result, "coupled run killed after the %.0f s timeout"
                                         % timeout_s), result)
    if check and result.returncode != 0:
        raise CoupledRunError(explain_failure(result, "coupled run failed with exit code %d"
                                       % result.returncode), result)
    return result


def parse_summary(text, prefix="yade_constant_force_peer:"):
    """key=value pairs of the last line starting with ``prefix`` (numbers converted), or {}."""
    line = None
    for l in text.splitlines():
        if l.startswith(prefix):
            line = l
    if line is None:
        return {}
    out = {}
    for k, v in re.findall(r"(\w+)=(\S+)", line[len(prefix):]):
        try:
            out[k] = int(v)
        except ValueError:
            try:
                out[k] = float(v)
            except ValueError:
                out[k] = v
    return out
