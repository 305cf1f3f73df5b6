"""The layers import one way (docs/architecture.md): modelkit/ imports nothing of the project;
plant/ and controllers/ only modelkit/ (and each other: the controllers use the plant's mixer); no
C file under them includes anything of fmus/; orchestrator/ nothing of the project; and no import
cycle between the project's modules, counting imports inside functions too.  Also what keeps the
sources a guide: no docstring or comment cites an issue number, and the project's name is nowhere in
orchestrator/ but its table of legacy SSP annotation names."""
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
    """``x._name`` only on ``self`` / ``cls`` / ``super()``; fast paths use the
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


# --- docs state contracts: no issue numbers in the sources, no project name in the generic layer

# the Python and C sources of the project (every folder a developer edits)
_SOURCE_ROOTS = PACKAGES + ("tests", "benchmarks", "scenarios", "docs")
# a citation of an issue by its number: the word, singular or plural, then a number (a "#" allowed)
_ISSUE_CITATION = re.compile(r"\bissues?\s*#?\s*\d", re.IGNORECASE)
# C comments, with string and character literals matched first so that "//" in a string is none
_C_TOKENS = re.compile(r'"(?:\\.|[^"\\\n])*"|\'(?:\\.|[^\'\\\n])*\'|/\*.*?\*/|//[^\n]*', re.DOTALL)


def _sources(suffixes):
    for top in _SOURCE_ROOTS:
        for f in sorted((ROOT / top).rglob("*")):
            if f.suffix in suffixes and f.is_file() and "__pycache__" not in f.parts:
                yield f


def _python_notes(text: str):
    """(line, text) of every comment and every module, class and function docstring."""
    import io
    import tokenize
    for tok in tokenize.generate_tokens(io.StringIO(text).readline):
        if tok.type == tokenize.COMMENT:
            yield tok.start[0], tok.string
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            doc = node.body[0] if node.body else None
            if isinstance(doc, ast.Expr) and isinstance(doc.value, ast.Constant) \
                    and isinstance(doc.value.value, str):
                yield doc.lineno, doc.value.value


def _c_notes(text: str):
    """(line, text) of every comment of a C source."""
    for m in _C_TOKENS.finditer(text):
        if m.group().startswith("/"):
            yield text.count("\n", 0, m.start()) + 1, m.group()


def _issue_citations(path: Path) -> list[str]:
    text = path.read_text(encoding="utf-8", errors="replace")
    if not _ISSUE_CITATION.search(text):          # most files: nothing to parse
        return []
    notes = _python_notes(text) if path.suffix == ".py" else _c_notes(text)
    rel = path.relative_to(ROOT).as_posix()
    return [f"{rel}:{line + note.count(chr(10), 0, m.start())}: "
            f"{' '.join(note[max(0, m.start() - 40):m.end() + 40].split())!r}"
            for line, note in notes for m in _ISSUE_CITATION.finditer(note)]


def test_no_docstring_or_comment_cites_an_issue_number():
    """A docstring or comment states the contract and the reason a reader needs; which issue
    asked for the code is history, kept in commit messages and CHANGELOG.md."""
    bad = [hit for f in _sources({".py", ".c", ".h"}) for hit in _issue_citations(f)]
    assert not bad, ("issue numbers in docstrings or comments (say what the code does instead):\n"
                     + "\n".join(bad))


def test_the_project_name_is_nowhere_in_the_generic_layer():
    """orchestrator/ knows no application: the project's name appears in no file of it (code,
    comments, C sources, its README), except the table of legacy SSP annotation names that
    ssp_format.py still reads."""
    legacy = ROOT / "orchestrator" / "ssp_format.py"
    allowed = set()
    for node in ast.parse(legacy.read_text()).body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "LEGACY_ANNOTATIONS"
                                                for t in node.targets):
            allowed = set(range(node.lineno, node.end_lineno + 1))
    assert allowed, "orchestrator/ssp_format.py: LEGACY_ANNOTATIONS not found (update this test)"
    name = "quad" + "fmu"
    bad = []
    for f in sorted((ROOT / "orchestrator").rglob("*")):
        if not f.is_file() or "__pycache__" in f.parts:
            continue
        try:
            lines = f.read_text(encoding="utf-8").splitlines()
        except UnicodeDecodeError:
            continue
        for i, line in enumerate(lines, 1):
            if name in line.lower() and not (f == legacy and i in allowed):
                bad.append(f"{f.relative_to(ROOT).as_posix()}:{i}: {line.strip()[:100]}")
    assert not bad, "the project's name in orchestrator/ (the generic layer):\n" + "\n".join(bad)
