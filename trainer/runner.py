"""One experiment runner for every driver (``compare`` and ``sweep``, both
tasks): many independent runs, each a job function writing files into a
folder, on one of two backends.

* ``--backend local`` (default): a process pool on this machine,
  ``--jobs`` worker processes (spawned, so a worker starts clean).
* ``--backend ray [--address auto|HOST:PORT]``: the same runs as Ray tasks,
  on a local Ray instance started for the command (``--jobs`` CPUs), or on
  an existing cluster (``--address``; ``--jobs`` then caps the runs in
  flight, default: every CPU of the cluster).

A run is ``Run(name, job, settings)``: ``job`` names a function
``"module:function"`` called as ``function(settings, out_dir)``; it writes
the run's files into ``out_dir`` and must depend on ``settings`` alone (so
both backends give the same bytes).  The worker runs it in a private
temporary folder and sends the files back; the driver writes them into
``STORE/.NAME.partial``, then ``run.json`` last (job, settings, CPU and
wall time, host), fsyncs and renames the folder to ``STORE/NAME``.  So a
run's folder exists only when the run finished, whichever backend ran it
and whether or not the machines share a disk, and the same command run
again skips it: a folder whose ``run.json`` names the same job and settings
is a finished run (other settings under the same name are an error that
says what to do).

A worker that dies (killed, out of memory, a crashed node) is reported on
stderr and its run is submitted again, up to ``retries`` more times; a job
that raises fails that run alone (reported at the end, the other runs go
on).  Ctrl-C stops the workers at the runner's next turn (within 0.2 s,
never inside a commit); every finished run is kept, and the same command
then runs the rest to the same bytes.  Progress is
one tqdm bar over all workers.
"""
from __future__ import annotations

import argparse
import importlib
import json
import os
import shutil
import socket
import sys
import tempfile
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

from needsbot.trainer import experiment as ex

__all__ = ["Run", "RunStore", "RunReport", "RunConflict", "BackendUnavailable",
           "add_options", "validate_options", "backend_from_args", "run_all",
           "run_with_options", "run_for_command", "summary_line", "execute", "RAY_INSTALL"]

BACKENDS = ("local", "ray")
RAY_INSTALL = ("pip install 'needsbot[cluster]' (in a checkout: pip install '.[cluster]', "
               "or make pyenv)")


class RunConflict(ValueError):
    """A run folder holds another run under the same name."""


class BackendUnavailable(RuntimeError):
    """The chosen backend cannot start (Ray missing, cluster unreachable)."""


@dataclass(frozen=True)
class Run:
    """One run: its folder name in the store, its job, its settings (JSON)."""
    name: str
    job: str
    settings: Dict[str, Any] = field(hash=False)


def _normal(obj) -> Any:
    """``obj`` as it reads back from JSON (tuples -> lists, numpy -> plain)."""
    return json.loads(json.dumps(ex.to_jsonable(obj)))


class RunStore:
    """The folders of finished runs, ``root/NAME`` (see the module doc)."""

    MARKER = "run.json"

    def __init__(self, root):
        self.root = Path(root)

    def path(self, run: Run) -> Path:
        return self.root / run.name

    def finished(self, run: Run) -> bool:
        """True if ``run`` is in the store; RunConflict if its folder holds
        a different run."""
        marker = self.path(run) / self.MARKER
        if not marker.is_file():
            return False
        try:
            held = json.loads(marker.read_text())
        except (OSError, ValueError) as e:
            raise RunConflict(f"{marker}: unreadable ({e}); delete {self.path(run)} to run "
                              f"it again") from None
        want = _normal(run.settings)
        if held.get("job") == run.job and held.get("settings") == want:
            return True
        theirs = held.get("settings") or {}
        diff = sorted(k for k in set(theirs) | set(want) if theirs.get(k) != want.get(k))
        what = (f"job {held.get('job')!r}, not {run.job!r}" if held.get("job") != run.job else
                "other settings (" + ", ".join(f"{k}: {theirs.get(k)!r} there, "
                                                f"{want.get(k)!r} asked" for k in diff[:3])
                + (", ..." if len(diff) > 3 else "") + ")")
        raise RunConflict(f"{self.path(run)} holds a run with {what}; use another output "
                          f"folder, or delete that folder to run it again")

    def commit(self, run: Run, files: Dict[str, bytes], meta: Dict[str, Any]) -> Path:
        """Write a finished run's files atomically (see the module doc)."""
        final = self.path(run)
        tmp = self.root / f".{run.name}.partial"
        if tmp.exists():
            shutil.rmtree(tmp)
        tmp.mkdir(parents=True)
        for rel, data in sorted(files.items()):
            p = tmp / rel
            p.parent.mkdir(parents=True, exist_ok=True)
            with open(p, "wb") as f:
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
        record = {"job": run.job, "settings": _normal(run.settings), **meta}
        with open(tmp / self.MARKER, "w") as f:
            json.dump(ex.to_jsonable(record), f, indent=2)
            f.write("\n")
            f.flush()
            os.fsync(f.fileno())
        if final.exists():   # an unfinished leftover (no run.json): replaced
            shutil.rmtree(final)
        os.rename(tmp, final)
        ex.fsync_dir(self.root)
        return final


def _resolve(job: str):
    module, _, name = job.partition(":")
    return getattr(importlib.import_module(module), name)


def execute(job: str, settings: Dict[str, Any]) -> Tuple[Dict[str, bytes], Dict[str, Any]]:
    """Run one job in this process (a worker): (its files, timing record)."""
    fn = _resolve(job)
    c0, t0 = time.process_time(), time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="needsbot-run-") as d:
        out = Path(d)
        fn(settings, out)
        files = {str(p.relative_to(out)): p.read_bytes()
                 for p in sorted(out.rglob("*")) if p.is_file()}
    return files, {"cpu_s": time.process_time() - c0, "wall_s": time.perf_counter() - t0,
                   "host": socket.gethostname(), "pid": os.getpid()}


# ---- backends ------------------------------------------------------------------------
# Each: submit(run) -> handle; poll(handles, timeout) -> [(handle, kind, value)] with kind
# "ok" (value: execute's result), "died" (the worker was lost) or "error" (the job
# raised; value: a one-line message); cancel(handles) stops work in flight (Ctrl-C);
# close() frees the workers.

def _ignore_sigint() -> None:
    """Pool workers leave Ctrl-C to the driver, which stops them."""
    import signal
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class LocalBackend:
    name = "local"

    def __init__(self, workers: int):
        self.workers = max(1, int(workers))
        self._pool: Optional[ProcessPoolExecutor] = None

    def _executor(self) -> ProcessPoolExecutor:
        if self._pool is None:
            import multiprocessing as mp
            self._pool = ProcessPoolExecutor(self.workers, mp_context=mp.get_context("spawn"),
                                             initializer=_ignore_sigint)
        return self._pool

    def submit(self, run: Run):
        return self._executor().submit(execute, run.job, run.settings)

    def poll(self, handles, timeout: float):
        done, _ = wait(list(handles), timeout=timeout, return_when=FIRST_COMPLETED)
        out = []
        broken = False
        for f in done:
            err = f.exception()
            if err is None:
                out.append((f, "ok", f.result()))
            elif isinstance(err, BrokenProcessPool):
                broken = True
                out.append((f, "died", "a pool worker process died"))
            else:
                out.append((f, "error", f"{type(err).__name__}: {err}"))
        if broken:
            # A dead worker breaks the whole pool: every run in flight fails with it
            # and is resubmitted to a new pool.
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None
        return out

    def cancel(self, handles=()) -> None:
        """Stop every worker now (Ctrl-C)."""
        if self._pool is None:
            return
        # concurrent.futures has no public way to stop running workers (before
        # Python 3.14's terminate_workers): terminate the processes we started.
        procs = list((getattr(self._pool, "_processes", None) or {}).values())
        self._pool.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            p.terminate()
        for p in procs:
            p.join(5)
        self._pool = None

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None


def _probe(address: str, timeout: float = 5.0) -> None:
    """BackendUnavailable at once if nothing listens at HOST:PORT (ray.init
    would retry for minutes)."""
    host, _, port = address.rpartition(":")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout):
            pass
    except ValueError:
        raise BackendUnavailable(f"--address {address!r}: give HOST:PORT of the Ray head "
                                 f"(or 'auto')") from None
    except OSError as e:
        raise BackendUnavailable(f"--backend ray: cannot start or reach the Ray cluster at "
                                 f"{address}: {e.strerror or e}; is `ray start --head` "
                                 f"running there?") from None


class RayBackend:
    name = "ray"

    def __init__(self, workers: Optional[int], address: Optional[str]):
        if address is None and "ray" not in sys.modules:
            # An instance of our own serves this machine alone: keep it on 127.0.0.1
            # (Ray's switch for that is this variable, read when Ray is imported).
            os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
        try:
            import ray
        except ImportError:
            raise BackendUnavailable(f"--backend ray needs Ray, which is not installed: "
                                     f"{RAY_INSTALL}") from None
        import logging
        self.ray = ray
        self.started = not ray.is_initialized()
        if self.started and address not in (None, "auto"):
            _probe(address)
        if self.started:
            try:
                if address is None:
                    # A Ray instance of our own on this machine ("local": never one
                    # found running), sized to --jobs.
                    ray.init(address="local", num_cpus=workers or os.cpu_count(),
                             include_dashboard=False, log_to_driver=False,
                             logging_level=logging.WARNING,
                             object_store_memory=256 * 1024 * 1024)
                else:
                    ray.init(address=address, log_to_driver=False,
                             logging_level=logging.WARNING)
            except Exception as e:  # ConnectionError, AuthenticationError, ValueError...
                first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
                where = f"the Ray cluster at {address}" if address else "a local Ray instance"
                raise BackendUnavailable(f"--backend ray: cannot start or reach {where}: "
                                         f"{first}") from None
        cpus = int(ray.cluster_resources().get("CPU", 1))
        self.workers = max(1, min(int(workers), cpus) if workers else cpus)
        self._remote = ray.remote(num_cpus=1, max_retries=0)(execute)
        self._died = (ray.exceptions.WorkerCrashedError, ray.exceptions.NodeDiedError,
                      ray.exceptions.ObjectLostError, ray.exceptions.OwnerDiedError,
                      getattr(ray.exceptions, "LocalRayletDiedError", ()),
                      getattr(ray.exceptions, "OutOfMemoryError", ()))

    def submit(self, run: Run):
        return self._remote.remote(run.job, run.settings)

    def poll(self, handles, timeout: float):
        ready, _ = self.ray.wait(list(handles), num_returns=1, timeout=timeout)
        out = []
        for ref in ready:
            try:
                out.append((ref, "ok", self.ray.get(ref)))
            except self._died as e:
                out.append((ref, "died", f"a Ray worker died ({type(e).__name__})"))
            except self.ray.exceptions.RayTaskError as e:
                cause = e.cause if getattr(e, "cause", None) is not None else e
                out.append((ref, "error", f"{type(cause).__name__}: {cause}"))
        return out

    def cancel(self, handles=()) -> None:
        """Stop the runs in flight now (Ctrl-C)."""
        for ref in handles:
            self.ray.cancel(ref, force=True)

    def close(self) -> None:
        """Stop the Ray instance if this command started it (a cluster's
        connection is only dropped)."""
        if self.started:
            self.ray.shutdown()
            self.started = False


# ---- command-line options ---------------------------------------------------------------

def add_options(p: argparse.ArgumentParser) -> None:
    """--backend, --address, --jobs, --retries (the same in every driver)."""
    g = p.add_argument_group("where the runs go (needsbot.trainer.runner)")
    g.add_argument("--backend", choices=BACKENDS, default="local",
                   help="local: a process pool on this machine; ray: Ray tasks on a local "
                        "Ray instance or, with --address, an existing cluster "
                        "(pip install '.[cluster]')")
    g.add_argument("--address", type=str, default=None,
                   help="with --backend ray: the cluster to use, 'auto' (the one `ray start` "
                        "made on this machine) or HOST:PORT of its head (default: start a "
                        "local Ray instance for this command)")
    g.add_argument("--jobs", type=int, default=None,
                   help="runs at once: worker processes (local; default 1) or Ray CPUs "
                        "(ray; default: all of the instance or cluster)")
    g.add_argument("--retries", type=int, default=2,
                   help="times a run whose worker died is submitted again")


def validate_options(ns) -> None:
    """ValueError naming the option (for parse_args_with_config's validate)."""
    if ns.jobs is not None and ns.jobs < 1:
        raise ValueError(f"--jobs {ns.jobs}: need at least 1")
    if ns.retries < 0:
        raise ValueError(f"--retries {ns.retries}: need 0 or more")
    if ns.address is not None and ns.backend != "ray":
        raise ValueError("--address is for --backend ray; add --backend ray or drop --address")


def backend_from_args(ns):
    """The backend the options name (BackendUnavailable if it cannot start)."""
    if ns.backend == "ray":
        return RayBackend(ns.jobs, ns.address)
    return LocalBackend(ns.jobs or 1)


# ---- the runner -------------------------------------------------------------------------

@dataclass
class RunReport:
    """What run_all did: runs ``finished`` now, ``skipped`` (found finished),
    ``retried`` {name: resubmissions}, ``failed`` {name: message}."""
    finished: List[str] = field(default_factory=list)
    skipped: List[str] = field(default_factory=list)
    retried: Dict[str, int] = field(default_factory=dict)
    failed: Dict[str, str] = field(default_factory=dict)
    interrupted: bool = False
    wall_s: float = 0.0

    def complete(self) -> bool:
        return not self.failed and not self.interrupted


def _say(msg: str, bar) -> None:
    if bar is not None and not bar.disable:
        bar.write(msg, file=sys.stderr)
    else:
        print(msg, file=sys.stderr, flush=True)


def run_all(runs: Sequence[Run], store: RunStore, backend, desc: str = "runs",
            show_progress: bool = True, retries: int = 2) -> RunReport:
    """Run every run not yet in ``store`` on ``backend`` (see the module doc);
    the caller closes the backend.  RunConflict (before anything runs) if a folder
    holds another run of the same name."""
    names = [r.name for r in runs]
    if len(set(names)) != len(names):
        raise ValueError("run_all: two runs share a name")
    report = RunReport()
    todo = []
    for r in runs:
        if store.finished(r):
            report.skipped.append(r.name)
        else:
            todo.append(r)
    t0 = time.perf_counter()
    bar = ex.progress(len(runs), desc, enabled=show_progress, unit="run")
    bar.update(len(report.skipped))
    attempts: Dict[str, int] = {}
    inflight: Dict[Any, Run] = {}
    queue = list(reversed(todo))
    window = 2 * backend.workers    # runs in flight: every worker busy, one more queued
    # Ctrl-C only sets a flag (ex.StopRequest), so it never lands inside a commit:
    # the loop stops at its next turn, keeps every run committed and stops the rest.
    with ex.StopRequest() as stop:
        try:
            while (queue or inflight) and not stop():
                while queue and len(inflight) < window:
                    r = queue.pop()
                    attempts[r.name] = attempts.get(r.name, 0) + 1
                    inflight[backend.submit(r)] = r
                for h, kind, value in backend.poll(list(inflight), timeout=0.2):
                    r = inflight.pop(h)
                    if kind == "ok":
                        files, meta = value
                        store.commit(r, files, dict(meta, attempts=attempts[r.name],
                                                    backend=backend.name))
                        report.finished.append(r.name)
                        bar.update(1)
                    elif kind == "died" and attempts[r.name] <= retries:
                        report.retried[r.name] = report.retried.get(r.name, 0) + 1
                        _say(f"{desc}: {value} with run {r.name} in flight; submitting it "
                             f"again (attempt {attempts[r.name] + 1} of {retries + 1})", bar)
                        queue.append(r)
                    else:
                        why = value if kind == "error" else f"{value}; gave up after " \
                                                             f"{attempts[r.name]} attempts"
                        report.failed[r.name] = why
                        _say(f"{desc}: run {r.name} failed: {why}", bar)
                        bar.update(1)
                    bar.set_postfix(retried=sum(report.retried.values()),
                                    failed=len(report.failed), refresh=False)
            if stop():
                report.interrupted = True
                backend.cancel(list(inflight))
        except KeyboardInterrupt:   # no flag handler (not the main thread)
            report.interrupted = True
            backend.cancel(list(inflight))
        finally:
            bar.close()
    report.wall_s = time.perf_counter() - t0
    return report


def run_with_options(ns, runs: Sequence[Run], store: RunStore, desc: str) -> RunReport:
    """run_all on the backend of the command-line options (add_options),
    closed after."""
    backend = backend_from_args(ns)
    try:
        return run_all(runs, store, backend, desc, ns.progress, ns.retries)
    finally:
        backend.close()


def run_for_command(ns, runs: Sequence[Run], out, desc: str,
                    stream=None) -> Optional[Tuple[RunReport, RunStore]]:
    """A command's runs: in ``--runs`` (default OUT/runs), on the backend of
    its options (add_options); prints the summary line (to ``stream``,
    default stdout).  None, after one line on stderr, if the backend cannot
    start or a folder holds another run."""
    store = RunStore(ns.runs or Path(out) / "runs")
    try:
        report = run_with_options(ns, runs, store, desc)
    except (BackendUnavailable, RunConflict) as e:
        print(f"{desc}: {e}", file=sys.stderr)
        return None
    print(summary_line(desc, report, store), file=stream or sys.stdout)
    return report, store


def summary_line(desc: str, report: RunReport, store: RunStore) -> str:
    """One line for the driver's output: what ran, what was kept, what failed."""
    parts = [f"{len(report.finished)} runs in {report.wall_s:.1f} s"]
    if report.skipped:
        parts.append(f"{len(report.skipped)} already finished (kept)")
    if report.retried:
        parts.append(f"{sum(report.retried.values())} resubmitted after a worker died ("
                     + ", ".join(sorted(report.retried)) + ")")
    if report.failed:
        parts.append(f"{len(report.failed)} failed (" + ", ".join(sorted(report.failed)) + ")")
    if report.interrupted:
        parts.append("interrupted: run the same command again to continue")
    return f"{desc}: " + "; ".join(parts) + f"; run folders in {store.root}"
