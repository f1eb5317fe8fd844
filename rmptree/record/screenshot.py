"""Pictures of recordings without a screen: the Rerun viewer run headless, for the README's demo pictures.

``python -m rmptree.record.screenshot [DEMO ...]`` (``make screenshots``) runs each demo to the end with the
viewer's timeline set to follow the data (so the picture shows the end of the run, the same every time) and
saves ``examples/screenshots/DEMO.png``. It needs a Vulkan driver (on Debian: ``apt-get install
mesa-vulkan-drivers``, software rendering) and takes ~10 s a picture; a developer's tool, not part of the tests.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

from ..errors import RmpTreeError

SIZE = (1280, 800)


class ScreenshotError(RmpTreeError, RuntimeError):
    """The headless viewer did not produce a picture (no Vulkan driver, a timeout, a bad recording)."""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _viewer() -> str:
    found = shutil.which("rerun", path=str(Path(sys.executable).parent)) or shutil.which("rerun")
    if found is None:
        raise ScreenshotError("the rerun viewer is not installed (pip install rerun-sdk)")
    return found


def screenshot(recording: str | Path, out: str | Path, *, size=SIZE, timeout: float = 120.0) -> Path:
    """Render ``recording`` (.rrd) in the headless viewer at ``size`` (width, height) px and save ``out``
    (.png). The viewer is driven over its control connection: it opens the file, the picture is taken once
    everything has loaded and a few frames have been drawn (the viewer's ``--screenshot-to`` shoots before a
    large recording's views are filled). Record with ``Recorder.play_state = "following"`` for a picture of
    the run's end. Raises ScreenshotError when no picture appears."""
    recording, out = Path(recording).resolve(), Path(out).resolve()
    if not recording.is_file():
        raise ScreenshotError(f"no recording at {recording}")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.unlink(missing_ok=True)
    from rerun.experimental import ViewerClient

    # RUST_LOG=error: the viewer turns its log lines into notification panels, which would sit over the plots.
    env = dict(os.environ, WGPU_BACKEND=os.environ.get("WGPU_BACKEND", "vulkan"), RERUN_ANALYTICS="0")
    env["RUST_LOG"] = "error"
    port = _free_port()
    command = [_viewer(), "--headless", "--port", str(port), "--window-size", f"{size[0]}x{size[1]}"]
    # The rerun script wraps a child binary: run it in its own process group and end the whole group.
    proc = subprocess.Popen(
        command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True
    )
    deadline = time.monotonic() + timeout
    problem = ""
    try:
        client = _connect(ViewerClient, port, proc, deadline)
        client.open(str(recording))
        while time.monotonic() < deadline:
            state = client.get_state()
            if state.recordings and not state.loading:
                break
            time.sleep(0.25)
        time.sleep(2.0)  # frames for the views to fill (software rendering)
        client.save_screenshot(str(out))
    except Exception as e:  # the viewer's own errors come as RuntimeError or ConnectionError
        problem = f"{type(e).__name__}: {e}"
    finally:
        try:
            os.killpg(proc.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
        _, err = proc.communicate(timeout=10)
    if not out.is_file() or out.stat().st_size == 0:
        tail = (err or b"").decode(errors="replace").strip().splitlines()[-3:]
        raise ScreenshotError(
            f"the headless viewer wrote no picture of {recording}: {problem} {' | '.join(tail)}"
        )
    _shrink(out, size[0])
    return out


def _connect(ViewerClient, port: int, proc, deadline: float):
    """A client of the viewer on ``port``, once it answers."""
    while True:
        if proc.poll() is not None:
            raise ScreenshotError(f"the headless viewer exited with code {proc.returncode}")
        try:
            client = ViewerClient.connect(f"rerun+http://127.0.0.1:{port}/proxy")
            client.get_state()
            return client
        except Exception:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.25)


def _shrink(path: Path, width: int) -> None:
    """Scale a (HiDPI, twice as large) picture down to ``width`` px and to a 128-colour palette: ~10x smaller,
    small enough to keep in the repository."""
    from PIL import Image  # a dependency of rerun-sdk

    with Image.open(path) as image:
        if image.width > width:
            image = image.resize((width, round(image.height * width / image.width)), Image.LANCZOS)
        image.convert("RGB").quantize(colors=128, method=Image.Quantize.MEDIANCUT).save(path, optimize=True)


def demo_screenshots(names=None, folder: str | Path | None = None, *, size=SIZE) -> list[Path]:
    """Run each demo (all of them by default) to its end, recorded with the timeline following the data,
    and save its picture as ``folder/NAME.png`` (default ``examples/screenshots``)."""
    from ..demos import demo_name, demos, examples_dir, find_demo, load_demo
    from .recorder import Recorder

    found = demos()
    names = list(found) if not names else names
    folder = Path(folder) if folder is not None else examples_dir() / "screenshots"
    pictures = []
    before = Recorder.play_state, Recorder.time_panel
    Recorder.play_state, Recorder.time_panel = "following", "collapsed"
    try:
        for name in names:
            path = find_demo(name, found)
            if path is None:
                raise ScreenshotError(f"no demo named {name!r}; the demos are {', '.join(found)}")
            slug = demo_name(path)
            recording = load_demo(path).main(out=folder / f"{slug}.rrd")
            pictures.append(screenshot(recording, folder / f"{slug}.png", size=size))
            Path(recording).unlink(missing_ok=True)
            print(f"{slug}: {pictures[-1]}")
    finally:
        Recorder.play_state, Recorder.time_panel = before
    return pictures


if __name__ == "__main__":
    demo_screenshots(sys.argv[1:] or None)
