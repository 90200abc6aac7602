"""Offscreen rendering: the platform choice and a real frame."""

from __future__ import annotations

import ctypes.util
import subprocess
import sys

import pytest

from retarget_lib import render


def _run(code: str, env_platform: str | None = None) -> subprocess.CompletedProcess:
    import os

    env = {k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"}
    if env_platform:
        env["PYOPENGL_PLATFORM"] = env_platform
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120
    )


def test_check_renders_a_frame_through_the_preferred_platform():
    out = _run(
        "from retarget_lib import render\n"
        "p, img = render.check((40, 30))\n"
        "print(p, img.shape, img.dtype, int(img.max()) > 0, int((img.sum(axis=2) > 0).sum()))"
    )
    assert out.returncode == 0, out.stderr
    platform, *rest = out.stdout.split(" ", 1)
    assert platform == render.available_platforms()[0]
    assert "(30, 40, 3) uint8 True" in rest[0]
    lit = int(rest[0].split()[-1])
    assert 50 < lit < 40 * 30  # the box covers part of the frame, not all of it


@pytest.mark.parametrize("platform", ["osmesa", "egl"])
def test_each_available_platform_renders(platform):
    if platform not in render.available_platforms():
        pytest.skip(f"{platform} library not installed here")
    out = _run("from retarget_lib import render; print(render.check()[0])", env_platform=platform)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == platform


def test_missing_library_names_the_debian_package(monkeypatch):
    monkeypatch.delenv("PYOPENGL_PLATFORM", raising=False)
    monkeypatch.setattr(ctypes.util, "find_library", lambda name: None)
    with pytest.raises(render.RenderUnavailableError, match="libosmesa6"):
        render.select_platform()
    with pytest.raises(render.RenderUnavailableError, match="libegl1"):
        render.select_platform("egl")


def test_unknown_platform_is_refused(monkeypatch):
    monkeypatch.delenv("PYOPENGL_PLATFORM", raising=False)
    with pytest.raises(render.RenderUnavailableError, match="must be one of"):
        render.select_platform("glx")


def test_platform_cannot_change_after_opengl_import():
    out = _run(
        "import os; os.environ['PYOPENGL_PLATFORM'] = 'osmesa'\n"
        "import OpenGL.GL\n"
        "from retarget_lib import render\n"
        "try:\n    render.select_platform('egl')\nexcept render.RenderUnavailableError as e:\n    print('refused:', e)\n"
    )
    if "libEGL is missing" in out.stdout:
        pytest.skip("EGL not installed here")
    assert "refused:" in out.stdout and "before importing OpenGL" in out.stdout, (
        out.stdout + out.stderr
    )


def test_command_line_check():
    out = subprocess.run(
        [sys.executable, "-m", "retarget_lib.render", "--check"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    assert "pyrender offscreen works through" in out.stdout


def test_a_pyrender_that_cannot_load_names_the_packages():
    out = _run(
        "import sys; sys.modules['pyrender'] = None\n"
        "from retarget_lib import render\n"
        "try:\n    render.check()\nexcept render.RenderUnavailableError as e:\n    print('refused:', e)\n"
    )
    assert "refused: pyrender could not be imported" in out.stdout, out.stdout + out.stderr
    assert "libglu1-mesa" in out.stdout
