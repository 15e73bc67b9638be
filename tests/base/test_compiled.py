"""The first run's compile notice (deltatol._compiled): one line when numba compiles a deltatol
kernel, nothing when every kernel comes from the cache, and the cache folder it names."""

from __future__ import annotations

import io
import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

from deltatol import _compiled

#: a small deltatol kernel: compiled on its first call with an empty cache (a second or two)
KERNEL = (
    "import numpy as np, sys; from deltatol import _compiled; _compiled.announce(sys.stdout); "
    "from deltatol.analysis.corners.branch import _normalise; _normalise(np.ones(3)); _compiled.finish()"
)


def _event(module: str, name: str = "kernel") -> SimpleNamespace:
    func = SimpleNamespace(__module__=module, __qualname__=name)
    return SimpleNamespace(data={"dispatcher": SimpleNamespace(py_func=func)})


def test_one_line_at_the_first_deltatol_kernel_and_the_total_at_the_end() -> None:
    stream = io.StringIO()
    listener = _compiled._Listener()
    listener.start(stream)
    listener.on_start(_event("numba.cpython.unicode"))  # another library's compile: no word
    listener.on_end(None)
    assert stream.getvalue() == "" and listener.summary() is None
    outer, inner = _event("deltatol.analysis.corners.gray", "_gray_kernel"), _event("deltatol.analysis.x", "callee")
    listener.on_start(outer)
    listener.on_start(inner)  # a callee compiled inside the kernel: not another kernel
    listener.on_end(None)
    listener.on_end(None)
    listener.on_start(_event("deltatol.analysis.statistics", "_moments"))
    listener.on_end(None)
    lines = stream.getvalue().splitlines()
    assert len(lines) == 1 and "compiling the numba kernels this job needs, once" in lines[0]
    assert listener.kernels == 2
    assert listener.summary() is not None and "compiled 2 numba kernels" in str(listener.summary())


def test_no_word_outside_a_command_and_a_closed_stream_breaks_nothing() -> None:
    """The listener lives for the process, the notice only from announce to finish: a compile
    after a command (the API, the next test) writes to no stale stream, and a stream closed under
    a command (a test's captured stderr) never breaks the compile."""
    listener = _compiled._Listener()
    kernel = _event("deltatol.analysis.statistics", "_moments")
    listener.on_start(kernel)  # before any command: nothing to tell, nothing raised
    listener.on_end(None)
    assert listener.summary() is None
    stream = io.StringIO()
    listener.start(stream)
    stream.close()
    listener.on_start(kernel)  # the stream is closed: the compile goes on
    listener.on_end(None)
    assert listener.kernels == 1
    assert listener.stop() is not None and listener.stream is None
    listener.on_start(kernel)  # after the command: counted by nobody
    listener.on_end(None)
    assert listener.kernels == 0


def test_cache_folder_follows_numba_cache_dir(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert _compiled.cache_folder() == tmp_path
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    readonly = tmp_path / "site" / "pkg"
    readonly.mkdir(parents=True)
    (readonly / "mod.py").write_text("")
    readonly.chmod(0o555)
    try:
        monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
        expected = tmp_path / "xdg" / "numba" if not os.access(readonly, os.W_OK) else readonly / "__pycache__"
        assert _compiled.cache_folder(str(readonly / "mod.py")) == expected  # root can write anyway
    finally:
        readonly.chmod(0o755)


def test_a_cold_cache_is_announced_and_a_warm_one_is_silent(tmp_path: Path) -> None:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    cold = subprocess.run([sys.executable, "-P", "-c", KERNEL], env=env, capture_output=True, text=True, check=True)
    assert "compiling the numba kernels this job needs, once" in cold.stdout, cold.stdout + cold.stderr
    assert str(tmp_path) in cold.stdout and "compiled 1 numba kernels" in cold.stdout
    assert any(tmp_path.rglob("*.nbi"))  # numba wrote its cache where the line says
    warm = subprocess.run([sys.executable, "-P", "-c", KERNEL], env=env, capture_output=True, text=True, check=True)
    assert warm.stdout == "", warm.stdout


def test_z95_is_scipys_quantile() -> None:
    # statistics.Z95 is a constant so that scipy.stats is not imported for it
    from scipy import stats

    from deltatol.analysis.statistics import Z95

    assert abs(Z95 - float(stats.norm.ppf(0.975))) <= 1e-15
