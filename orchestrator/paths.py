"""Where an FMU path of a scenario points: absolute, next to the scenario, the project root, the cwd."""
from __future__ import annotations

from pathlib import Path


def project_root(start: Path) -> Path | None:
    for p in [start, *start.parents]:
        if (p / "pyproject.toml").exists():
            return p
    return None


def resolve_fmu_path(text: str, base_dir: Path) -> tuple[Path | None, list[Path]]:
    p = Path(text).expanduser()
    if p.is_absolute():
        return (p if p.exists() else None), [p]
    tried = [(base_dir / p)]
    root = project_root(base_dir.resolve())
    if root is not None:
        tried.append(root / p)
    tried.append(Path.cwd() / p)
    for c in tried:
        if c.exists():
            return c.resolve(), tried
    return None, tried

