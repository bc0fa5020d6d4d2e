"""Synthetic driving scenes: a deterministic generator of rosbag2 bags (and MOTChallenge folders) of a vehicle
driving through a street with pedestrians and cars, with exact ground truth for the tracker's calibration.

    from stmot_ros.synth import generate, preset
    result = generate(preset("default", seed=1), "bags/synth")   # bags/synth + bags/synth_mot

Modules, one concept each: :mod:`~stmot_ros.synth.options` (settings, presets), :mod:`~stmot_ros.synth.road`
(centreline geometry), :mod:`~stmot_ros.synth.trajectory` (ego motion), :mod:`~stmot_ros.synth.scene`
(layout of movers and props), :mod:`~stmot_ros.synth.projection` (pinhole camera, CameraModel conventions),
:mod:`~stmot_ros.synth.textures` / :mod:`~stmot_ros.synth.appearance` (procedural looks),
:mod:`~stmot_ros.synth.render` (OpenCV painter's renderer, label image), :mod:`~stmot_ros.synth.frame`
(one frame's picture and ground truth, visibility), :mod:`~stmot_ros.synth.detector` (simulated detector),
:mod:`~stmot_ros.synth.odometry` (noisy 50 Hz odometry), :mod:`~stmot_ros.synth.output` (messages and files),
:mod:`~stmot_ros.synth.generator` (the run). Nothing happens at import.
"""
from __future__ import annotations

from stmot_ros.synth.errors import SynthError
from stmot_ros.synth.generator import SynthResult, camera_model, frame_stamps, generate
from stmot_ros.synth.options import PRESETS, SynthOptions, preset

__all__ = ["PRESETS", "SynthError", "SynthOptions", "SynthResult", "camera_model", "frame_stamps", "generate",
           "preset"]
