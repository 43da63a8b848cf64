"""The one GIF writer: frame delays in milliseconds, looping, validation."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from emdp_drive._media import frame_ms_for, gif_bytes, write_gif
from emdp_drive.errors import ConfigError


def _frames(count: int = 4) -> list[np.ndarray]:
    return [np.full((8, 12, 3), 40 * k, np.uint8) for k in range(count)]


def test_delay_is_in_milliseconds_and_it_loops(tmp_path):
    """The demo's bug: imageio's ``duration=0.2`` is 0.2 ms -- no delay, no loop."""
    path = write_gif(tmp_path / "clip.gif", _frames(), frame_ms=200)
    with Image.open(path) as image:
        assert image.n_frames == 4
        assert image.info["loop"] == 0
        for index in range(image.n_frames):
            image.seek(index)
            assert image.info["duration"] == 200
            assert np.asarray(image.convert("RGB"))[0, 0, 0] == 40 * index


def test_short_delays_are_raised_and_play_once_is_possible():
    data = gif_bytes(_frames(2), frame_ms=0.2, loop=None)
    import io

    with Image.open(io.BytesIO(data)) as image:
        assert image.info["duration"] == 20  # browsers show < 20 ms at 100 ms
        assert "loop" not in image.info
    assert frame_ms_for(0.1, 2) == 200 and frame_ms_for(0.001) == 20


def test_bad_frames_are_config_errors():
    with pytest.raises(ConfigError, match="no frames"):
        gif_bytes([], frame_ms=100)
    with pytest.raises(ConfigError, match="frame 1 has shape"):
        gif_bytes([np.zeros((8, 8, 3), np.uint8), np.zeros((4, 8, 3), np.uint8)], frame_ms=100)
    with pytest.raises(ConfigError, match="frame_ms"):
        gif_bytes(_frames(1), frame_ms=0)


def test_report_clips_use_the_writer(tmp_path):
    from emdp_drive.cli.eval import main

    out = tmp_path / "report"
    assert main(["eval", "--policy", "constant-velocity", "--suite", "basic", "--report", str(out),
                 "--no-progress"]) == 1  # fmt: skip
    with Image.open(out / "clips" / "cut_in.gif") as image:
        assert image.info["loop"] == 0 and image.info["duration"] >= 100
