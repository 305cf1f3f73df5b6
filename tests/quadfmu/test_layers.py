"""The layers import one way (docs/architecture.md): modelkit/ imports nothing of the project;
plant/ and controllers/ only modelkit/ (and each other: the controllers use the plant's mixer); no
C file under them includes anything of fmus/; orchestrator/ nothing of the project; and no import
cycle between the project's modules, counting imports inside functions too."""
from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("modelkit", "plant", "controllers", "fmus", "orchestrator", "quadfmu")
# what each layer may import from the project (besides itself)
ALLOWED = {"modelkit": set(), "plant": {"modelkit"}, "controllers": {"modelkit", "plant"},
           "orchestrator": set()}


def _modules():
    for pkg in PACKAGES:
        for f in sorted((ROOT / pkg).rglob("*.py")):
            rel = f.relative_to(ROOT).with_suffix("")
            parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
            yield ".".join(parts), f


def _imports(name: str, path: Path):
    """(imported module, line) for every import of the file, relative ones resolved."""
    tree = ast.parse(path.read_text(), str(path))
    pkg = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            yield base, node.lineno
            for a in node.names:          # `from pkg import module`
                yield f"{base}.{a.name}", node.lineno


def test_each_layer_imports_only_the_layers_below():
    bad = []
    for name, path in _modules():
        layer = name.split(".")[0]
        if layer not in ALLOWED:
            continue
        for mod, line in _imports(name, path):
            top = mod.split(".")[0]
            if top in PACKAGES and top != layer and top not in ALLOWED[layer]:
                bad.append(f"{path.relative_to(ROOT)}:{line} imports {mod}")
    assert not bad, "imports against the layers (docs/architecture.md):\n" + "\n".join(bad)


def test_no_model_source_includes_the_fmu_framework():
    framework = {f.name for f in (ROOT / "fmus" / "c").glob("*.h")}
    bad = []
    for pkg in ("modelkit", "plant", "controllers"):
        for f in sorted((ROOT / pkg).rglob("*.[ch]")):
            for inc in re.findall(r'#\s*include\s*"([^"]+)"', f.read_text()):
                if Path(inc).name in framework or "fmus" in Path(inc).parts or inc.startswith("fmi"):
                    bad.append(f"{f.relative_to(ROOT)} includes {inc}")
    assert not bad, "\n".join(bad)


def test_no_import_cycle():
    mods = dict(_modules())
    graph = {}
    for name, path in mods.items():
        deps = set()
        for mod, _ in _imports(name, path):
            while mod and mod not in mods:
                mod = mod.rpartition(".")[0]
            if mod and mod != name and not name.startswith(mod + "."):   # a package's own __init__
                deps.add(mod)
        graph[name] = deps
    cycles, state = [], {}

    def visit(n, stack):
        state[n] = 1
        stack.append(n)
        for d in sorted(graph[n]):
            if state.get(d) == 1:
                cycles.append(stack[stack.index(d):] + [d])
            elif d not in state:
                visit(d, stack)
        stack.pop()
        state[n] = 2

    for n in sorted(graph):
        if n not in state:
            visit(n, [])
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(c) for c in cycles)


# attributes with a leading underscore that are public API by convention (namedtuple, ctypes)
_PUBLIC_BY_CONVENTION = {"_replace", "_asdict", "_fields", "_fields_", "_make"}
# a module's own markers on objects it made or owns (read and written by that module alone)
_OWN_MARKERS = ("_quadfmu_", "_cx_")
# third-party internals with no public equivalent, each said where it is used:
# fmpy's per-instance function table (orchestrator/backends/fmi.py caches it per FMU class, tested
# equal to fmpy's own)
_THIRD_PARTY = {("orchestrator/backends/fmi.py", "_functions")}


def test_no_module_reads_another_objects_private_attribute():
    """Issue 27: ``x._name`` only on ``self`` / ``cls`` / ``super()``; fast paths use the
    capabilities their contracts declare (docs/architecture.md)."""
    bad = []
    for name, path in _modules():
        rel = path.relative_to(ROOT).as_posix()
        for node in ast.walk(ast.parse(path.read_text())):
            if not (isinstance(node, ast.Attribute) and node.attr.startswith("_")
                    and not node.attr.startswith("__")):
                continue
            v = node.value
            if isinstance(v, ast.Name) and v.id in ("self", "cls"):
                continue
            if isinstance(v, ast.Call) and isinstance(v.func, ast.Name) and v.func.id == "super":
                continue
            if node.attr in _PUBLIC_BY_CONVENTION or node.attr.startswith(_OWN_MARKERS) \
                    or (rel, node.attr) in _THIRD_PARTY:
                continue
            bad.append(f"{rel}:{node.lineno}: {ast.unparse(v)}.{node.attr}")
    assert not bad, "private attributes read across objects:\n" + "\n".join(bad)
