"""Run a YADE script coupled to a fluid program: one MPMD mpirun job, YADE = rank 0.

    mpirun --bind-to none -x OMP_WAIT_POLICY=PASSIVE -x PYTHONUNBUFFERED=1 \
        -n 1 yade -j1 -n -x <script> <args> : -n 1 <fluid program> <args>

Plain Python (no yade needed). ``run_coupled`` returns a ``RunResult`` or raises
``CoupledRunError`` / ``CoupledRunTimeout`` with the relevant part of the output.
"""
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field

__all__ = ["RunResult", "CoupledRunError", "CoupledRunTimeout", "mpi_env", "coupled_env", "build_command",
           "run_coupled", "parse_summary"]

ROOT_ENV = {"OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1"}


@dataclass
class RunResult:
    command: list
    returncode: int
    stdout: str
    stderr: str
    elapsed_s: float
    timed_out: bool = False
    extra: dict = field(default_factory=dict)

    @property
    def output(self):
        return self.stdout + ("\n" if self.stdout and self.stderr else "") + self.stderr


class CoupledRunError(RuntimeError):
    """The coupled job failed (non-zero exit). ``.result`` holds the full RunResult."""

    def __init__(self, message, result):
        super().__init__(message)
        self.result = result


class CoupledRunTimeout(CoupledRunError):
    """The coupled job did not end within the wall-clock timeout (it was killed)."""


def mpi_env(base=None, extra=None):
    """Environment for mpirun: ``base`` (default os.environ) plus Open MPI's run-as-root
    permission when running as root, plus ``extra``."""
    env = dict(os.environ if base is None else base)
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        env.update(ROOT_ENV)
    env.update(extra or {})
    return env


def coupled_env(default_liquid_threads):
    """Environment of a coupled job: mpi_env plus passive OpenMP waits, unbuffered Python, and the
    liquid's OpenMP threads: the user's OMP_NUM_THREADS when set (a restart must keep the interrupted
    run's count to continue bit for bit), else ``default_liquid_threads``."""
    threads = os.environ.get("OMP_NUM_THREADS") or str(int(default_liquid_threads))
    return mpi_env(extra={"OMP_NUM_THREADS": threads, "OMP_WAIT_POLICY": "PASSIVE", "PYTHONUNBUFFERED": "1"})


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


_CAUSE_RE = re.compile(
    r"FATAL|Traceback|Error|error:|MPI_ABORT|exited on signal|Exit code|non-zero|"
    r"Segmentation|Aborted|refused|terminate called|not found", re.I)


def _explain(result, what):
    lines = result.output.splitlines()
    causes = [l for l in lines if _CAUSE_RE.search(l)]
    tail = lines[-25:]
    msg = ["%s: %s" % (what, " ".join(result.command))]
    if causes:
        msg.append("relevant lines:\n  " + "\n  ".join(causes[:15]))
    msg.append("last output lines:\n  " + "\n  ".join(tail))
    return "\n".join(msg)


def _descendants(pid):
    """PIDs of all descendants of ``pid`` (Linux /proc), children first."""
    children = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open("/proc/%s/stat" % d) as f:
                    ppid = int(f.read().rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue
            children.setdefault(ppid, []).append(int(d))
    out, todo = [], [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            out.append(c)
            todo.append(c)
    return out


def kill_job(proc):
    """Stop the mpirun we started and every process below it; returns (stdout, stderr, pids)."""
    job = _descendants(proc.pid) if os.path.isdir("/proc") else []
    out, err = "", ""
    for sig, grace in ((signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(proc.pid, sig)  # the session/group of the mpirun we started
        except ProcessLookupError:
            pass
        for pid in job:  # ranks may sit in their own process groups
            try:
                os.kill(pid, sig)
            except ProcessLookupError:
                pass
        try:
            out, err = proc.communicate(timeout=grace)
        except subprocess.TimeoutExpired:
            continue
        deadline = time.monotonic() + grace
        while time.monotonic() < deadline and any(os.path.exists("/proc/%d" % p) for p in job):
            time.sleep(0.05)
        if not any(os.path.exists("/proc/%d" % p) for p in job):
            break
    return out or "", err or "", [proc.pid] + job


def run_job(cmd, *, env, cwd, timeout_s=None):
    """Runs an MPI job (or any command) in its own session with its output on ours; returns its exit code,
    or None when it ran past `timeout_s` and was stopped with everything below it (kill_job), so no rank
    is left running."""
    return run_job_keeping_tail(cmd, env=env, cwd=cwd, timeout_s=timeout_s)[0]


def run_job_keeping_tail(cmd, *, env, cwd, timeout_s=None, tail_lines=400):
    """run_job that also returns the last `tail_lines` lines the job wrote (stdout and stderr, each still
    passed on to ours as it comes), where mpirun says which rank died and how: (exit code or None, tail)."""
    import collections
    import threading
    proc = subprocess.Popen(cmd, env=env, cwd=cwd, start_new_session=True, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, errors="replace", bufsize=1)
    tail = collections.deque(maxlen=tail_lines)

    def tee(source, sink):
        for line in source:
            sink.write(line)
            sink.flush()
            tail.append(line)

    threads = [threading.Thread(target=tee, args=(proc.stdout, sys.stdout), daemon=True),
               threading.Thread(target=tee, args=(proc.stderr, sys.stderr), daemon=True)]
    for t in threads:
        t.start()
    try:
        rc = proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        kill_job(proc)
        rc = None
    for t in threads:
        t.join(timeout=5.0)
    return rc, "".join(tail)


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
        raise CoupledRunTimeout(_explain(result, "coupled run killed after the %.0f s timeout"
                                         % timeout_s), result)
    if check and result.returncode != 0:
        raise CoupledRunError(_explain(result, "coupled run failed with exit code %d"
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
