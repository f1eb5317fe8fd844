"""The screenshot tool's parts that need no GPU: a missing recording is refused by name, and a picture is
shrunk to the width asked for with a small palette."""

import pytest

from rmptree.record import screenshot as shot


def test_a_missing_recording_is_refused(tmp_path):
    with pytest.raises(shot.ScreenshotError, match="no recording"):
        shot.screenshot(tmp_path / "none.rrd", tmp_path / "none.png")


def test_pictures_are_shrunk_to_the_width_and_a_palette(tmp_path):
    from PIL import Image

    path = tmp_path / "big.png"
    Image.linear_gradient("L").resize((512, 320)).convert("RGB").save(path)
    shot._shrink(path, 256)
    with Image.open(path) as image:
        assert image.size == (256, 160) and image.mode == "P"
        assert len(image.getcolors()) <= 128


def test_recorded_text_keeps_only_what_the_viewer_can_draw():
    from rmptree.record.drawing import _drawable, viewer_text

    text = "x ← x − ε_t V⊥V⊥ᵀ∇ψ, ‖J‖² ≤ 3, q̇ ∈ Rⁿ, ├── a → b ☃"
    out = viewer_text(text)
    assert all(_drawable(c) for c in out)
    assert "V_perpV_perp^T" in out and "<-" in out and "├──" in out and "ε" in out and out.endswith("?")
    assert viewer_text("plain ascii") == "plain ascii"
