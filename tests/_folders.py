"""Folders of small Waymo Open Motion scenarios (the Nocturne / GPUDrive JSON layout the reader
documents), written by the tests: every file has its own track ids, like a real dataset."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from _datasets import scene, waymo_objects


def scenario_dict(index: int, num_steps: int = 40) -> dict:
    """Scenario ``index``: the kernel-made ego (the SDC), a car ahead (a track to predict), a
    pedestrian, a cyclist and a parked car (also a track to predict), with ids offset by ``1000 * index``; the ego's
    heading and the lane differ per scenario."""
    truth = scene(num_steps=num_steps, heading0=0.1 * index)
    base = 1000 * index
    objects = waymo_objects(truth, id_offset=base)
    parked = {  # 25 m to the side of the ego's start, never moving
        "id": base + 500,
        "type": "vehicle",
        "length": 4.5,
        "width": 1.8,
        "position": [{"x": 10.0, "y": 20.0, "z": 0.0}] * num_steps,
        "heading": [0.0] * num_steps,
        "velocity": [{"x": 0.0, "y": 0.0}] * num_steps,
        "valid": [True] * num_steps,
    }
    objects.append(parked)
    c, s = np.cos(0.1 * index), np.sin(0.1 * index)
    lane = [{"x": 10.0 + 15.0 * k * c, "y": -5.0 + 15.0 * k * s, "z": 0.0} for k in range(30)]
    return {
        "name": f"scene-{index}.json",
        "scenario_id": f"s{index:03d}",
        "objects": objects,
        "roads": [{"id": 400, "type": "lane", "geometry": lane}],
        "metadata": {
            "sdc_track_index": 0,
            "objects_of_interest": [],
            "tracks_to_predict": [{"track_index": 1}, {"track_index": 4}],
        },
    }


def womd_folder(root: Path, count: int = 4, num_steps: int = 40) -> list[Path]:
    """``count`` scenario files ``root/scene-<k>.json``; returns their paths in name order."""
    root.mkdir(parents=True, exist_ok=True)
    paths = []
    for index in range(count):
        path = root / f"scene-{index}.json"
        path.write_text(json.dumps(scenario_dict(index, num_steps)))
        paths.append(path)
    return paths
