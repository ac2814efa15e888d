"""Running a coupled job, whatever the DEM backend: the MPI environment (Open MPI's run-as-root permission,
passive OpenMP waits), a runner that keeps the output's tail, and a timeout that kills the job's whole
process tree. The backends' launchers (sphdem/yade/launcher.py, sphdem/liggghts/run.py) build their
commands and hand them here."""
import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field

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
    """Environment of a coupled job: mpi_env plus passive OpenMP waits, unbuffered Python, the liquid's
    OpenMP threads (the user's OMP_NUM_THREADS when set: a restart must keep the interrupted run's count
    to continue bit for bit; else ``default_liquid_threads``), and Open MPI's yield-when-idle (unless the
    user set it): a rank waiting in MPI (YADE in FoamCoupling's exchange, LIGGGHTS ranks in a collective)
    gives up its core instead of spinning. The two programs of a coupled run take turns, so on a quiet
    machine this costs nothing (tiny mixer under YADE: 11.5 s against 12.6 s spinning); with one other
    CPU-bound process on this 2-core machine a spinning YADE held a core while the liquid waited for one,
    and the run slowed more than 80-fold, yielding 2.0-fold (benchmarks/busy_machine.py)."""
    threads = os.environ.get("OMP_NUM_THREADS") or str(int(default_liquid_threads))
    return mpi_env(extra={"OMP_NUM_THREADS": threads, "OMP_WAIT_POLICY": "PASSIVE", "PYTHONUNBUFFERED": "1",
                          "OMPI_MCA_mpi_yield_when_idle": os.environ.get("OMPI_MCA_mpi_yield_when_idle", "1")})


_CAUSE_RE = re.compile(
    r"FATAL|Traceback|Error|error:|MPI_ABORT|exited on signal|Exit code|non-zero|"
    r"Segmentation|Aborted|refused|terminate called|not found", re.I)


def explain_failure(result, what):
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
