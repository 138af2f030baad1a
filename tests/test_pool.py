"""Worker pools: start method chosen for safety, warm workers, results independent of it."""

from __future__ import annotations

import multiprocessing
import sys
import threading
import types

import pytest

from scenarios.pool import NATIVE_THREAD_MODULES, process_pool, start_method


def _loaded(name: str) -> bool:
    """Module-level (picklable): whether ``name`` is imported in the worker."""
    return name in sys.modules


@pytest.mark.skipif("fork" not in multiprocessing.get_all_start_methods(),
                    reason="no fork on this platform")
def test_fork_only_while_this_process_runs_one_thread(monkeypatch):
    """Asserts that fork is chosen single-threaded and forkserver once another thread runs."""
    for name in NATIVE_THREAD_MODULES:  # imported by earlier tests (e.g. the rerun recorder)
        monkeypatch.delitem(sys.modules, name, raising=False)
    monkeypatch.setattr(threading, "active_count", lambda: 1)
    assert start_method() == "fork"
    monkeypatch.setattr(threading, "active_count", lambda: 2)  # e.g. a tqdm monitor thread
    assert start_method() == "forkserver"


@pytest.mark.skipif("fork" not in multiprocessing.get_all_start_methods(),
                    reason="no fork on this platform")
def test_no_fork_once_a_module_with_native_threads_is_imported(monkeypatch):
    """Asserts that an imported rerun (Rust threads, unseen by threading) rules out fork."""
    monkeypatch.setattr(threading, "active_count", lambda: 1)
    monkeypatch.setitem(sys.modules, "rerun", types.ModuleType("rerun"))
    assert start_method() == "forkserver"


@pytest.mark.parametrize("method", ["fork", "spawn"])
def test_workers_have_the_warm_up_modules_before_the_first_task(method):
    """Asserts that a worker imported the warm-up modules before running anything."""
    if method not in multiprocessing.get_all_start_methods():
        pytest.skip(f"no {method} on this platform")
    with process_pool(1, modules=("json", "colorsys"), method=method) as pool:
        assert pool.submit(_loaded, "colorsys").result()
