"""Noise seeds of a shipped scenario, set the one way every caller does it (the reproduction's
``--seeds``, the tuner's training and held-out seeds).

Seed s of a scenario: the scenario's ``seed`` = s, and the sensor instances the generator ships
(``sensor`` and ``mocap``: s; ``attitude``: s + 1000, as scenarios/generate.py draws them) get
their own ``seed`` parameter, so that two sensors never share a noise sequence.
"""
from __future__ import annotations

import tomllib
from pathlib import Path

SENSOR_SEED_OFFSETS = (("sensor", 0), ("mocap", 0), ("attitude", 1000))


def seed_overrides(scenario, seed: int) -> dict:
    """Overrides giving ``scenario`` (a path or a parsed dict) the noise seed ``seed``."""
    raw = scenario if isinstance(scenario, dict) else tomllib.loads(Path(scenario).read_text(encoding="utf-8"))
    instances = raw.get("instances", {})
    ov = {"seed": int(seed)}
    for inst, offset in SENSOR_SEED_OFFSETS:
        if inst in instances:
            ov[f"{inst}.seed"] = int(seed) + offset
    return ov
