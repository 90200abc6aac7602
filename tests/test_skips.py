"""CI's rule on skipped tests (tests/conftest.py): only skips this machine is expected to make pass."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from conftest import expected_skip

from retarget_lib.rnn import kernel

ROOT = Path(__file__).resolve().parents[1]


def test_which_skips_are_expected(monkeypatch):
    assert "OSMesa" in expected_skip("egl library not installed here")
    assert expected_skip("no offscreen OpenGL on this machine") is None
    assert expected_skip("the Khronos glTF validator (node ...) is not installed") is None
    reason = "no C compiler: the LSTM steps run as torch operations"
    monkeypatch.setattr(kernel, "_compiler", lambda: "/usr/bin/cc")
    assert expected_skip(reason) is None  # a compiler that exists must be used
    monkeypatch.setattr(kernel, "_compiler", lambda: None)
    assert "torch operations" in expected_skip(reason)


@pytest.mark.parametrize(
    ("reason", "status"), [("no offscreen OpenGL", 1), ("EGL not installed here", 0)]
)
@pytest.mark.slow
def test_an_unexpected_skip_fails_the_run_and_an_expected_one_is_named(tmp_path, reason, status):
    (tmp_path / "conftest.py").write_text((ROOT / "tests" / "conftest.py").read_text())
    (tmp_path / "test_one.py").write_text(
        textwrap.dedent(f"""
        import pytest

        def test_skipped():
            pytest.skip({reason!r})
    """)
    )
    env = {"PATH": "/usr/bin:/bin", "RETARGET_NO_SILENT_SKIPS": "1"}
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(tmp_path)],
                          capture_output=True, text=True, env=env, cwd=tmp_path)  # fmt: skip
    assert done.returncode == status, done.stdout
    assert ("UNEXPECTED SKIP" in done.stdout) == bool(status)
    assert ("skipped, as expected here" in done.stdout) == (not status)
