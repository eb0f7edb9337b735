"""``brdffit fit`` over many tables: read, fit and write one table at a time.

- **Bounded memory.** At most ``jobs`` tables are in memory at once, each read, fitted
  and dropped by its own worker thread; the main thread writes each table's JSON
  (atomically) as soon as its fit ends and rewrites ``summary.csv`` after each table.
  Peak memory does not grow with the number of tables.
- **Nothing lost.** A table that cannot be read (``FormatError``, ``OSError``) or whose
  fit rejects it (``ValueError``) is reported and the run goes on; so is a fit that did
  not converge (its JSON is written, marked ``converged: false``). ``--resume`` skips a
  table whose JSON holds the same input checksum (sha256) and options.
- **Ctrl-C** (SIGINT) stops after the tables in progress are saved; a second Ctrl-C
  abandons them. Either way the run lists what was done and what was not, and exits 130.
"""

from __future__ import annotations

import atexit
import hashlib
import logging
import math
import os
import queue
import signal
import sys
import threading
from collections import deque
from concurrent.futures import FIRST_COMPLETED, Future, wait
from dataclasses import dataclass, field, replace

from . import _summary_csv
from ._fit_options import Settings
from ._sampling import subsample

log = logging.getLogger("brdffit.cli")

#: Exit statuses (the module docstring of brdffit.cli._fit documents them for --help).
EXIT_OK, EXIT_BAD_INPUT, EXIT_FIT_FAILED, EXIT_INTERRUPTED = 0, 1, 3, 130


@dataclass
class Outcome:
    """What became of one table."""

    index: int
    path: str
    status: str = "pending"  # fitted, resumed, failed, abandoned, pending
    result: object = None  # the FitResult (read back from its JSON when resumed)
    error: str = ""  # why the table failed
    notes: list[str] = field(default_factory=list)  # lines printed with the result
    n_negative: int = 0  # samples with a negative channel (kept as data)
    n_samples: int = 0


def sha256(path: str) -> str:
    with open(path, "rb") as fh:
        return hashlib.file_digest(fh, "sha256").hexdigest()


def read_table(path: str, settings: Settings):
    """``(samples, notes)``: the table as fitted (subsampled for MERL and RGL tables)."""
    import brdffit

    ext = os.path.splitext(path)[1].lower()
    max_theta = float(settings.kwargs["max_theta"])
    n = settings.samples
    if ext == ".binary":
        full = brdffit.load(path)
        samples, drawn = subsample(full, n, settings.seed, max_theta)
        del full
        if drawn.fitted < drawn.in_domain:
            note = (
                f"fitting {drawn.fitted:,} of {drawn.total:,} valid cells ({drawn.in_domain:,} "
                f"within {max_theta:g} deg; --samples N to change, --all-samples for all)"
            )
        else:
            note = (
                f"fitting all {drawn.fitted:,} cells within {max_theta:g} deg of "
                f"{drawn.total:,} valid cells"
            )
        return samples, [note]
    if ext == ".bsdf":
        if n is None:
            raise ValueError(f"{path}: an RGL table has no cells to take all of; give --samples N")
        # direction pairs are drawn uniformly over both hemispheres; (1 - cos max_theta)^2
        # of them fall in the fit domain, so draw enough to keep n there
        inside = (1.0 - math.cos(math.radians(max_theta))) ** 2
        drawn_pairs = int(math.ceil(n / max(inside, 1e-6) * 1.1)) + 64
        full = brdffit.load(path, n=drawn_pairs, seed=settings.seed)
        samples, drawn = subsample(full, n, settings.seed, max_theta)
        note = f"fitting {drawn.fitted:,} direction pairs within {max_theta:g} deg (--samples N)"
        return samples, [note]
    return brdffit.load(path), []


def _fit_one(outcome: Outcome, settings: Settings, digest: str | None) -> Outcome:
    """Read and fit one table (in a worker thread); the main thread writes the result."""
    import brdffit

    outcome = replace(outcome)  # the worker's own copy
    path = outcome.path
    try:
        digest = digest or sha256(path)
        samples, outcome.notes = read_table(path, settings)
    except (ValueError, OSError) as err:  # FormatError is a ValueError
        return replace(outcome, status="failed", error=f"cannot read: {_reason(err, path)}")
    outcome.n_negative = int(samples.meta.n_negative or 0)
    outcome.n_samples = len(samples)
    try:
        result = brdffit.fit(samples, settings.model, **settings.kwargs)
    except ValueError as err:
        return replace(outcome, status="failed", error=f"cannot fit: {_reason(err, path)}")
    del samples
    result.source = {
        "path": path,
        "sha256": digest,
        "bytes": os.path.getsize(path),
        "options": settings.recorded(path),
    }
    return replace(outcome, status="fitted", result=result)


def _reason(err: BaseException, path: str) -> str:
    """The error's message without a leading repetition of the table's path."""
    text = str(err)
    if isinstance(err, OSError) and err.strerror:
        return err.strerror
    for prefix in (f"{path}: ", f"{os.path.abspath(path)}: "):
        if text.startswith(prefix):
            return text[len(prefix) :]
    return text


def resumable(path: str, out: str, settings: Settings):
    """``(result or None, digest or None, why)``: the fit in ``out`` if it is this table's."""
    import brdffit

    if not os.path.isfile(out):
        return None, None, ""
    try:
        digest = sha256(path)
    except OSError:
        return None, None, ""  # the worker reports the unreadable table
    try:
        old = brdffit.FitResult.from_json(out)
    except (ValueError, OSError, KeyError, TypeError) as err:
        return None, digest, f"{out} cannot be read back ({err}); fitting again"
    src = old.source or {}
    if src.get("sha256") != digest:
        return None, digest, f"{out} was fitted from another file; fitting again"
    if src.get("options") != settings.recorded(path):
        return None, digest, f"{out} was fitted with other options; fitting again"
    return old, digest, ""


class _Interrupt:
    """SIGINT: the first stops the run after the tables in progress, the second abandons them."""

    def __init__(self, say):
        self.count = 0
        self.say = say

    def __call__(self, signum, frame):
        self.count += 1
        if self.count == 1:
            self.say(
                "brdffit fit: interrupted: stopping after the table(s) in progress "
                "(Ctrl-C again to abandon them)"
            )
        else:
            raise KeyboardInterrupt


class _Workers:
    """``n`` daemon threads that run ``fn`` on what they are given, one call at a time.

    Daemon threads, so that an abandoned table does not hold the exit; the same threads
    for the whole run, so that each keeps one allocator arena (a new thread per table
    left each table's freed memory in another arena, and the peak grew with the count).
    """

    def __init__(self, n: int, fn):
        self.fn = fn
        self.queue: queue.SimpleQueue = queue.SimpleQueue()
        self.threads = [
            threading.Thread(target=self._loop, daemon=True, name=f"brdffit-fit-{k}")
            for k in range(n)
        ]
        for t in self.threads:
            t.start()

    def submit(self, *args) -> Future:
        fut: Future = Future()
        self.queue.put((fut, args))
        return fut

    def _loop(self) -> None:
        while (item := self.queue.get()) is not None:
            fut, args = item
            try:
                fut.set_result(self.fn(*args))
            except BaseException as err:  # noqa: BLE001 - handed to the main thread
                fut.set_exception(err)

    def close(self, wait: bool) -> None:
        """Stop the threads; with ``wait``, return once they have ended.

        A thread still ending when the interpreter finalizes (freeing its last table's
        arrays in XLA's C++ code) aborted the process with status 134 after a good run,
        so a run that abandoned nothing waits for them.
        """
        for _ in self.threads:
            self.queue.put(None)
        if wait:
            for t in self.threads:
                t.join()


def _end_now_if_busy(threads, code: int) -> None:
    """At exit: end the process at once if an abandoned table's solve is still running.

    Registered with ``atexit`` when a second Ctrl-C abandons tables. Python finalizes
    the interpreter after the exit handlers, and a daemon thread that comes back from
    XLA then is killed inside XLA's C++ frames, which aborts the process (status 134
    instead of 130). Everything to keep is already written (atomically) and flushed.
    """
    if any(t.is_alive() for t in threads):
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)


class Run:
    """One ``brdffit fit`` run over ``tables`` (see the module docstring)."""

    def __init__(self, tables, outputs, settings: Settings, *, resume=False, strict=False,
                 jobs=1, progress=None):  # fmt: skip
        self.tables = list(tables)
        self.outputs = outputs
        self.settings = settings
        self.resume = resume
        self.strict = strict
        self.jobs = max(1, int(jobs))
        self.progress = progress
        self.outcomes = [Outcome(i, p) for i, p in enumerate(self.tables)]
        self.bar = None

    # -- printing (above the progress bar) -------------------------------------------------
    def say(self, text: str, err: bool = True) -> None:
        stream = sys.stderr if err else sys.stdout
        if self.bar is not None and not self.bar.disable:
            self.bar.write(text, file=stream)
        else:
            print(text, file=stream, flush=True)

    # -- the run ---------------------------------------------------------------------------
    def execute(self) -> int:
        from tqdm.auto import tqdm

        digests: dict[int, str] = {}
        todo = deque()
        for o in self.outcomes:
            out = self.outputs.json[o.index]
            if self.resume:
                old, digest, why = resumable(o.path, out, self.settings)
                if digest:
                    digests[o.index] = digest
                if old is not None:
                    o.status, o.result = "resumed", old
                    self.say(f"{o.path}: skipped: {out} holds its fit (same sha256 and options)")
                    continue
                if why:
                    self.say(f"{o.path}: {why}")
            todo.append(o.index)
        if any(o.status == "resumed" for o in self.outcomes):
            self._write_summary()

        # --progress / --no-progress, else a bar on a terminal when there is more than one
        disable = {True: False, False: True, None: None if len(todo) > 1 else True}
        self.bar = tqdm(
            total=len(todo), unit="table", desc="brdffit fit", file=sys.stderr,
            disable=disable[self.progress], dynamic_ncols=True,
        )  # fmt: skip
        stop = _Interrupt(self.say)
        in_main = threading.current_thread() is threading.main_thread()
        old_handler = signal.signal(signal.SIGINT, stop) if in_main else None
        inflight: dict[Future, int] = {}
        workers = _Workers(min(self.jobs, max(len(todo), 1)), _fit_one)
        try:
            while todo or inflight:
                while todo and len(inflight) < self.jobs and not stop.count:
                    i = todo.popleft()
                    fut = workers.submit(self.outcomes[i], self.settings, digests.get(i))
                    inflight[fut] = i
                if not inflight:
                    break
                done, _ = wait(list(inflight), timeout=0.25, return_when=FIRST_COMPLETED)
                for fut in done:
                    i = inflight.pop(fut)
                    self._finish(fut.result())
        except KeyboardInterrupt:
            stop.count = max(stop.count, 2)
            for i in inflight.values():
                self.outcomes[i].status = "abandoned"
            if inflight:
                atexit.register(_end_now_if_busy, workers.threads, EXIT_INTERRUPTED)
        finally:
            workers.close(wait=not inflight)
            if in_main:
                signal.signal(signal.SIGINT, old_handler)
            self.bar.close()
        return self._report(interrupted=stop.count > 0)

    def _finish(self, outcome: Outcome) -> None:
        """Write one table's JSON, print its result and rewrite the summary."""
        out = self.outputs.json[outcome.index]
        if outcome.status == "fitted":
            try:
                outcome.result.to_json(out)
            except OSError as err:
                outcome.status = "failed"
                outcome.error = f"cannot write {out} ({err.strerror or err})"
        # recorded only once written: a Ctrl-C during the write leaves the table not done
        self.outcomes[outcome.index] = outcome
        if outcome.status == "fitted":
            res = outcome.result
            lines = [f"{outcome.path}  ->  {out}"]
            lines += [f"  {n}" for n in outcome.notes]
            lines.append(replace(res, warnings=[]).summary())
            self.say("\n".join(lines), err=False)
            for w in res.warnings:
                self.say(f"{outcome.path}: warning {w.code}: {w.message}")
            if not res.converged and "not-converged" not in {w.code for w in res.warnings}:
                self.say(f"{outcome.path}: error: the fit did not converge ({res.message})")
        else:
            self.say(f"{outcome.path}: error: {outcome.error}")
        self._write_summary()
        self.bar.update(1)

    def _write_summary(self) -> None:
        if self.outputs.summary is None:
            return
        rows = [
            _summary_csv.row_of(
                o.path,
                "" if o.status == "failed" else self.outputs.json[o.index],
                o.status,
                o.result,
                o.error,
            )
            for o in self.outcomes
            if o.status in ("fitted", "resumed", "failed")
        ]
        try:
            _summary_csv.write(self.outputs.summary, rows)
        except OSError as err:
            self.say(f"brdffit fit: error: cannot write {self.outputs.summary} ({err.strerror})")

    # -- the end ---------------------------------------------------------------------------
    def _failed_fit(self, o: Outcome) -> str:
        """Why a fitted table counts as failed (exit status 3), or ''."""
        res = o.result
        if res is None:
            return ""
        if not res.converged:
            return f"did not converge ({res.message})"
        if self.strict and res.warnings:
            return "warnings under --strict: " + ", ".join(w.code for w in res.warnings)
        return ""

    def _report(self, interrupted: bool) -> int:
        groups: dict[str, list[Outcome]] = {}
        for o in self.outcomes:
            groups.setdefault(o.status, []).append(o)
        ok = groups.get("fitted", []) + groups.get("resumed", [])
        unread = groups.get("failed", [])
        ok.sort(key=lambda o: o.index)
        unfit = [(o, why) for o in ok if (why := self._failed_fit(o))]
        not_done = sorted(groups.get("abandoned", []) + groups.get("pending", []),
                          key=lambda o: o.index)  # fmt: skip
        negative = [o for o in self.outcomes if o.n_negative]
        if negative:  # real data (noise, out-of-gamut colour), kept and fitted: said once
            log.info(
                "%d of %d tables hold samples with a negative channel, kept as data: %s",
                len(negative), len(self.outcomes),
                ", ".join(f"{o.path} ({o.n_negative} of {o.n_samples})" for o in negative),
            )  # fmt: skip
        if self.outputs.summary is not None:
            self._write_summary()
        several = len(self.tables) > 1
        if several or interrupted or unread or unfit:
            counts = [f"{len(groups.get('fitted', []))} fitted"]
            if groups.get("resumed"):
                counts.append(f"{len(groups['resumed'])} skipped (--resume)")
            counts.append(f"{len(unread)} failed")
            if unfit:
                counts.append(f"{len(unfit)} did not pass")
            if not_done:
                counts.append(f"{len(not_done)} not done")
            lines = [f"brdffit fit: {len(self.tables)} table(s): " + ", ".join(counts)]
            lines += [f"  failed: {o.path}: {o.error}" for o in unread]
            lines += [f"  did not pass: {o.path}: {why}" for o, why in unfit]
            if interrupted:
                lines.append("  done: " + (", ".join(o.path for o in ok) or "none"))
                lines.append("  not done: " + (", ".join(o.path for o in not_done) or "none"))
            if self.outputs.summary is not None:
                lines.append(f"  summary: {self.outputs.summary}")
            self.say("\n".join(lines))
        if interrupted:
            return EXIT_INTERRUPTED
        if unread:
            return EXIT_BAD_INPUT
        if unfit:
            return EXIT_FIT_FAILED
        return EXIT_OK
