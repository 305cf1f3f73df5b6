"""Vehicle parameter files: one TOML file per vehicle, nothing hidden in code."""
from __future__ import annotations

import tomllib
from pathlib import Path

HERE = Path(__file__).parent


def available() -> list[str]:
    """Names of the shipped vehicles (file stems)."""
    return sorted(p.stem for p in HERE.glob("*.toml"))


def load_vehicle(name: str = "f450") -> dict[str, float]:
    """Plant parameters of a shipped vehicle, or of a TOML file given by path.

    Returns only the numeric parameters (``name`` and ``description`` dropped).
    """
    path = Path(name)
    if not path.suffix:
        path = HERE / f"{name}.toml"
    if not path.exists():
        raise FileNotFoundError(
            f"vehicle '{name}' not found: no file {path}; shipped vehicles: {', '.join(available())}"
        )
    with open(path, "rb") as f:
        data = tomllib.load(f)
    return {k: float(v) for k, v in data.items() if k not in ("name", "description")}
