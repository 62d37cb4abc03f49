"""The worker pool: each input in a worker process with a hard time limit (a HANG kills the
worker and replaces it) and a memory limit."""

from __future__ import annotations

import multiprocessing as mp
import multiprocessing.connection as mpc
import sys
import time
from collections.abc import Callable, Iterable
from typing import Any

from benchmarks.fuzz.inputs import DEFAULT_TIME_LIMIT_S, MEMORY_LIMIT_BYTES, FuzzInput
from benchmarks.fuzz.pipeline import Probe, classify, pipeline


# ---- the worker pool ------------------------------------------------------------------------
def _worker_main(conn: Any, stage: Callable[[FuzzInput, Probe], str],
                 memory_limit: int | None, buf: Any) -> None:
    if memory_limit:
        try:
            import resource

            # on top of what the forked worker already maps: a parent that has imported
            # much (a pytest worker after the service, Ray and browser tests) leaves a child
            # whose inherited address space is most of a fixed 3 GB, and an ordinary 50 km
            # lane's plan then hit the limit (a MemoryError reported as a FAILURE in CI)
            limit = memory_limit + _mapped_bytes()
            resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
        except (ImportError, ValueError, OSError):
            pass
    sys.setrecursionlimit(max(sys.getrecursionlimit(), 1000))
    while True:
        try:
            inp = conn.recv()
        except EOFError:
            return
        if inp is None:
            return
        try:
            res = classify(stage, inp, buf)
        except MemoryError:
            res = {"id": inp.id, "outcome": "FAILURE", "error": "MemoryError",
                   "where": "-", "last_frame": "-", "stage": "?", "elapsed_s": 0.0}
        conn.send(res)


def _mapped_bytes() -> int:
    """This process's current address-space size [bytes] (0 where /proc is not there)."""
    import os

    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return 0


class _Worker:
    def __init__(self, ctx: Any, stage: Callable, memory_limit: int | None) -> None:
        self.conn, child = ctx.Pipe()
        self.stage = ctx.Array("c", 64, lock=False)
        self.proc = ctx.Process(target=_worker_main,
                                args=(child, stage, memory_limit, self.stage), daemon=True)
        self.proc.start()
        child.close()
        self.inp: FuzzInput | None = None
        self.t0 = 0.0

    def kill(self) -> None:
        self.proc.kill()
        self.proc.join(5)
        self.conn.close()


def run_inputs(inputs: Iterable[FuzzInput], stage: Callable[[FuzzInput, Probe], str] = pipeline,
               *, workers: int = 2, time_limit_s: float = DEFAULT_TIME_LIMIT_S,
               memory_limit: int | None = MEMORY_LIMIT_BYTES,
               on_result: Callable[[FuzzInput, dict[str, Any]], None] | None = None,
               ) -> list[tuple[FuzzInput, dict[str, Any]]]:
    """Run every input in a pool of worker processes (forked, reused); an input over the
    time limit is a HANG (its worker is killed and replaced), a worker that dies is a
    FAILURE. Returns (input, result) pairs in completion order."""
    ctx = mp.get_context("fork")
    pool = [_Worker(ctx, stage, memory_limit) for _ in range(max(1, workers))]
    it = iter(inputs)
    out: list[tuple[FuzzInput, dict[str, Any]]] = []
    exhausted = False

    def done(w: _Worker, res: dict[str, Any]) -> None:
        assert w.inp is not None
        out.append((w.inp, res))
        if on_result is not None:
            on_result(w.inp, res)
        w.inp = None

    try:
        while True:
            for i, w in enumerate(pool):
                if w.inp is None and not exhausted:
                    nxt = next(it, None)
                    if nxt is None:
                        exhausted = True
                        break
                    try:
                        w.conn.send(nxt)
                    except (BrokenPipeError, OSError):
                        w.kill()
                        pool[i] = w = _Worker(ctx, stage, memory_limit)
                        w.conn.send(nxt)
                    w.inp, w.t0 = nxt, time.perf_counter()
            busy = [w for w in pool if w.inp is not None]
            if not busy:
                break
            now = time.perf_counter()
            wait_s = max(0.0, min(w.t0 + time_limit_s for w in busy) - now)
            ready = mpc.wait([w.conn for w in busy], timeout=wait_s)
            for i, w in enumerate(pool):
                if w.inp is None:
                    continue
                if w.conn in ready:
                    try:
                        res = w.conn.recv()
                    except (EOFError, OSError):
                        w.proc.join(5)
                        code = w.proc.exitcode
                        res = {"id": w.inp.id, "outcome": "FAILURE",
                               "error": f"WorkerDied(exit {code})", "where": "-",
                               "last_frame": "-",
                               "stage": w.stage.value.decode(errors="replace") or "?",
                               "elapsed_s": time.perf_counter() - w.t0}
                        inp = w.inp
                        w.kill()
                        pool[i] = _Worker(ctx, stage, memory_limit)
                        pool[i].inp = inp
                        done(pool[i], res)
                        continue
                    done(w, res)
                elif time.perf_counter() - w.t0 >= time_limit_s:
                    inp = w.inp
                    hung_in = w.stage.value.decode(errors="replace") or "?"
                    w.kill()
                    pool[i] = _Worker(ctx, stage, memory_limit)
                    pool[i].inp = inp
                    done(pool[i], {"id": inp.id, "outcome": "HANG", "error": "Timeout",
                                   "message": f"over the {time_limit_s:g} s time limit",
                                   "where": "-", "last_frame": "-", "stage": hung_in,
                                   "elapsed_s": time.perf_counter() - w.t0})
    finally:
        for w in pool:
            try:
                w.conn.send(None)
            except (BrokenPipeError, OSError):
                pass
        for w in pool:
            w.proc.join(2)
            if w.proc.is_alive():
                w.kill()
    return out
