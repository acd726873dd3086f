"""Structure of ``src/dfid_fmi``: short functions, no import circle, modules that fit in a head.

The three rules, read from the source's AST (nothing is imported):

1. **No function or method over 80 lines.** The length of a ``def``/``async def`` (at any depth:
   module functions, methods, nested functions) is ``end_lineno - lineno + 1`` — from the ``def``
   line to its last line, decorators excluded, its docstring and any nested function included.

2. **No import circle between modules of the package.** Every module is a node (a package is its
   ``__init__``). Every ``import``/``from … import`` in a module's AST counts, at module level and
   inside functions alike (a function-level import hides a circle from the interpreter, not from
   the design). Edges:

   - ``import dfid_fmi.a.b`` → ``dfid_fmi.a.b`` (the longest prefix that is a module); the parent
     packages the interpreter runs on the way are not edges.
   - ``from X import name`` (``X`` resolved when relative) → ``X.name`` when that is a module
     (``from . import targets``), otherwise → ``X``.
   - **A package's ``__init__``**: its own ``from .sub import name`` lines are ordinary edges to its
     submodules, so a package that re-exports its submodules is not a circle by itself. An edge from
     a module *inside* a package (at any depth) to that package's ``__init__`` is followed through the
     ``__init__``'s re-exports to the module that defines the name (``from . import Rig`` in
     ``rig/fmu.py`` is an edge to ``rig/base.py`` when ``rig/__init__`` has ``from .base import
     Rig``); it stays an edge to the ``__init__`` only when the name is defined in the ``__init__``
     itself (a ``def``, a ``class``, an assignment, an import of something outside the package) or
     cannot be found there. A module outside the package importing from it gets the edge to the
     ``__init__`` — that ``__init__`` is what it runs.

   The circles are the strongly connected components (Tarjan) of more than one module; each is
   reported with one path round it and the file:line of every import on that path.

3. **No module over 600 lines** unless its module docstring says why, with a sentence containing
   the fixed phrase ``stays one module because`` followed by the reason (matched case-insensitively,
   line breaks and repeated spaces read as one space, at least three words after the phrase).
"""

from __future__ import annotations

import ast
import re
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

import pytest

import dfid_fmi

SRC = Path(dfid_fmi.__file__).resolve().parent          # .../src/dfid_fmi
MAX_FUNCTION_LINES = 80
MAX_MODULE_LINES = 600
REASON_PHRASE = "stays one module because"


# ---------------------------------------------------------------------------------------------------
# helpers (each takes the package folder, so the tests below can run them on a synthetic package)

def _modules(pkg_dir: Path) -> dict[str, Path]:
    """Dotted module name → file, for every ``.py`` under ``pkg_dir`` (a package is its ``__init__``)."""
    root = pkg_dir.parent
    found = {}
    for path in sorted(pkg_dir.rglob("*.py")):
        parts = path.relative_to(root).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        found[".".join(parts)] = path
    return found


def _parse(path: Path) -> ast.Module:
    return ast.parse(path.read_text(encoding="utf-8"), filename=str(path))


def long_functions(pkg_dir: Path, limit: int = MAX_FUNCTION_LINES) -> list[str]:
    """``file:line name N lines`` for every function or method longer than ``limit`` lines."""
    found = []
    for path in sorted(pkg_dir.rglob("*.py")):
        for node in ast.walk(_parse(path)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > limit:
                    found.append(f"{path.relative_to(pkg_dir.parent)}:{node.lineno} {node.name} {n} lines")
    return found


def long_modules(pkg_dir: Path, limit: int = MAX_MODULE_LINES) -> list[str]:
    """``file N lines`` for every module over ``limit`` lines whose docstring does not say why."""
    found = []
    for path in sorted(pkg_dir.rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        n = len(text.splitlines())
        if n > limit and not _says_why(ast.get_docstring(ast.parse(text)) or ""):
            found.append(f"{path.relative_to(pkg_dir.parent)} {n} lines")
    return found


def _says_why(docstring: str) -> bool:
    flat = " ".join(docstring.split()).lower()
    at = flat.find(REASON_PHRASE)
    return at >= 0 and len(re.findall(r"\w+", flat[at + len(REASON_PHRASE):])) >= 3


@dataclass
class _Graph:
    edges: dict[str, dict[str, list[str]]] = field(default_factory=dict)   # src → dst → ["file:line"]

    def add(self, src: str, dst: str, where: str) -> None:
        if src != dst:
            wheres = self.edges.setdefault(src, {}).setdefault(dst, [])
            if where not in wheres:                          # one line importing several names: once
                wheres.append(where)


def _absolute(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    """The absolute dotted name ``from … import`` reads from."""
    if node.level == 0:
        return node.module or ""
    parts = module.split(".")
    if not is_package:
        parts = parts[:-1]                                   # a module's package
    parts = parts[:len(parts) - (node.level - 1)]
    return ".".join(parts + ([node.module] if node.module else []))


def _longest_module(name: str, modules) -> str | None:
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        if ".".join(parts[:i]) in modules:
            return ".".join(parts[:i])
    return None


def _definer(package: str, name: str, modules, trees, seen=()) -> str:
    """The module that defines ``name`` as ``package``'s ``__init__`` binds it, re-exports followed."""
    if (package, name) in seen:
        return package
    seen = seen + ((package, name),)
    tree = trees[package]
    for node in tree.body:                                   # the ``__init__``'s own top level
        if isinstance(node, ast.ImportFrom):
            source = _absolute(package, True, node)
            for alias in node.names:
                if alias.name == "*" and source in modules and source.startswith(package + "."):
                    if _binds(trees[source], name):
                        return _follow(source, name, modules, trees, seen)
                elif (alias.asname or alias.name) == name:
                    if not source.startswith(package + "."):
                        return package                       # imported from outside: the __init__'s own
                    if f"{source}.{alias.name}" in modules:
                        return f"{source}.{alias.name}"      # from . import sub
                    if source in modules:
                        return _follow(source, alias.name, modules, trees, seen)
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if (alias.asname or alias.name.split(".")[0]) == name:
                    target = _longest_module(alias.name, modules)
                    inside = target and target.startswith(package + ".")
                    return target if inside and alias.asname else package
    return package                                           # defined here, or not found: the __init__


def _follow(module: str, name: str, modules, trees, seen) -> str:
    """``module`` binds ``name``: a package's ``__init__`` is followed further, a plain module is it."""
    is_package = modules[module].name == "__init__.py"
    return _definer(module, name, modules, trees, seen) if is_package else module


def _binds(tree: ast.Module, name: str) -> bool:
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and node.name == name:
            return True
        if isinstance(node, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            if any(isinstance(n, ast.Name) and n.id == name for t in targets for n in ast.walk(t)):
                return True
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            if any((a.asname or a.name.split(".")[0]) == name for a in node.names):
                return True
    return False


def import_graph(pkg_dir: Path) -> _Graph:
    """Every import of every module of the package, at any depth of the AST, as module → module edges."""
    files = _modules(pkg_dir)
    trees = {m: _parse(p) for m, p in files.items()}
    graph = _Graph()
    for module, tree in trees.items():
        is_package = files[module].name == "__init__.py"
        rel = files[module].relative_to(pkg_dir.parent)
        for node in ast.walk(tree):
            where = f"{rel}:{getattr(node, 'lineno', '?')}"
            if isinstance(node, ast.Import):
                for alias in node.names:
                    target = _longest_module(alias.name, files)
                    if target:
                        graph.add(module, target, where)
            elif isinstance(node, ast.ImportFrom):
                source = _absolute(module, is_package, node)
                if source not in files:
                    continue                                 # outside the package (numpy, ...)
                # an import from an enclosing package's __init__: follow its re-exports
                enclosing = module.startswith(source + ".")
                for alias in node.names:
                    if f"{source}.{alias.name}" in files:
                        graph.add(module, f"{source}.{alias.name}", where)
                    elif enclosing and alias.name != "*":
                        graph.add(module, _definer(source, alias.name, files, trees), where)
                    else:
                        graph.add(module, source, where)
    return graph


def _strongly_connected(edges: dict[str, dict[str, list[str]]]) -> list[list[str]]:
    """Tarjan's strongly connected components (iterative), the ones of more than one node."""
    index, low, on_stack, stack, comps = {}, {}, set(), [], []
    nodes = sorted(set(edges) | {d for ds in edges.values() for d in ds})
    counter = 0
    for start in nodes:
        if start in index:
            continue
        work = [(start, iter(sorted(edges.get(start, {}))))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(edges.get(w, {})))))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        comps.append(sorted(comp))
    return sorted(comps)


def _cycle_in(comp: list[str], edges) -> list[str]:
    """One path round a strongly connected component, from its first module back to it (BFS)."""
    start, members = comp[0], set(comp)
    parent, queue = {start: None}, [start]
    for v in queue:
        for w in sorted(edges.get(v, {})):
            if w == start:
                path = [v]
                while parent[path[-1]] is not None:
                    path.append(parent[path[-1]])
                return list(reversed(path)) + [start]
            if w in members and w not in parent:
                parent[w] = v
                queue.append(w)
    raise AssertionError(f"no cycle in component {comp}")


def import_circles(pkg_dir: Path) -> list[str]:
    """One line per circle: ``a -> b -> a  (a.py:3, b.py:12)``."""
    edges = import_graph(pkg_dir).edges
    found = []
    for comp in _strongly_connected(edges):
        path = _cycle_in(comp, edges)
        wheres = [w for a, b in zip(path, path[1:]) for w in edges[a][b]]
        more = f" [component of {len(comp)}: {', '.join(comp)}]" if len(comp) > len(path) - 1 else ""
        found.append(f"{' -> '.join(path)}  ({', '.join(wheres)}){more}")
    return found


# ---------------------------------------------------------------------------------------------------
# the rules on src/dfid_fmi

def test_no_function_over_80_lines():
    found = long_functions(SRC)
    assert not found, f"functions over {MAX_FUNCTION_LINES} lines:\n" + "\n".join(found)


def test_no_import_circle():
    found = import_circles(SRC)
    assert not found, "import circles:\n" + "\n".join(found)


def test_no_module_over_600_lines_unless_its_docstring_says_why():
    found = long_modules(SRC)
    assert not found, (f"modules over {MAX_MODULE_LINES} lines whose docstring has no "
                       f"'{REASON_PHRASE} …':\n" + "\n".join(found))


# ---------------------------------------------------------------------------------------------------
# the helpers can fail: a synthetic package in a temporary folder

def _write(root: Path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        path = root / "pkg" / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))
    return root / "pkg"


def test_a_long_function_is_found_with_decorators_excluded(tmp_path):
    body = "\n".join(f"    x{i} = {i}" for i in range(78))        # def + 78 + return = 80 lines
    pkg = _write(tmp_path, {
        "__init__.py": "",
        "a.py": f"@staticmethod\n@staticmethod\ndef ok():\n{body}\n    return 0\n",
        "b.py": f"class C:\n    def too_long(self):\n{textwrap.indent(body, '    ')}\n"
                f"        y = 1\n        return 0\n",
        "c.py": f"def outer():\n    async def inner():\n{textwrap.indent(body, '    ')}\n"
                f"        y = 1\n        return 0\n    return inner\n",
    })
    assert long_functions(pkg) == ["pkg/b.py:2 too_long 81 lines",
                                   "pkg/c.py:1 outer 83 lines", "pkg/c.py:2 inner 81 lines"]


def test_a_long_module_needs_the_phrase_in_its_docstring(tmp_path):
    filler = "x = 1\n" * 600
    pkg = _write(tmp_path, {
        "__init__.py": "",
        "short.py": '"""Short."""\n' + "x = 1\n" * 599,                      # 600 lines: allowed
        "bare.py": '"""No reason given."""\n' + filler,
        "why.py": '"""The reader.\n\nIt stays one\n  module because its three parsers share one state machine."""\n'
                  + filler,
        "tooshort.py": '"""It stays one module because yes."""\n' + filler,
        "comment.py": "# stays one module because it is long and that is that\n" + filler,
    })
    assert long_modules(pkg) == ["pkg/bare.py 601 lines", "pkg/comment.py 601 lines", "pkg/tooshort.py 601 lines"]


def test_an_import_circle_is_found_at_function_level_and_through_an_init(tmp_path):
    pkg = _write(tmp_path, {
        "__init__.py": "from .a import A\n",
        "a.py": "A = 1\ndef f():\n    from .b import B\n    return B\n",
        "b.py": "from . import a\nB = 2\n",                                 # a <-> b, a's side in a function
        "sub/__init__.py": "from .x import X\nfrom .y import Y\nHERE = 3\n",
        "sub/x.py": "X = 1\n",
        "sub/y.py": "from . import X\nY = 2\n",                             # re-export: y -> x, no circle
        "sub/z.py": "def g():\n    from . import HERE\n    return HERE\n",  # defined in __init__: z -> sub
        "sub/w.py": "import pkg.c\n",
        "c.py": "from pkg.sub.w import *\n",                                 # absolute imports: c <-> sub.w
        "d.py": "from .sub import X\n",                                      # outside: d -> sub (__init__)
    })
    edges = import_graph(pkg).edges
    assert set(edges["pkg.sub.y"]) == {"pkg.sub.x"}
    assert set(edges["pkg.sub.z"]) == {"pkg.sub"}                             # HERE is the __init__'s own
    assert set(edges["pkg.d"]) == {"pkg.sub"}
    circles = import_circles(pkg)
    assert circles == ["pkg.a -> pkg.b -> pkg.a  (pkg/a.py:3, pkg/b.py:1)",
                       "pkg.c -> pkg.sub.w -> pkg.c  (pkg/c.py:1, pkg/sub/w.py:1)"]


def test_a_package_init_importing_its_submodules_is_no_circle(tmp_path):
    pkg = _write(tmp_path, {
        "__init__.py": "from .core import run\nfrom .zoo import ZOO\n",
        "core.py": "from .zoo import ZOO\ndef run():\n    from . import zoo\n    return zoo\n",
        "zoo/__init__.py": "from .targets import T\nZOO = {}\n",
        "zoo/targets.py": "T = 1\ndef g():\n    from .. import core\n    return core\n",
    })
    # zoo.targets -> core -> zoo (the __init__, core is outside it) -> zoo.targets: a real circle
    assert import_circles(pkg) == [
        "pkg.core -> pkg.zoo -> pkg.zoo.targets -> pkg.core  "
        "(pkg/core.py:1, pkg/core.py:3, pkg/zoo/__init__.py:1, pkg/zoo/targets.py:3)"]
    (pkg / "zoo" / "targets.py").write_text("T = 1\n")
    assert import_circles(pkg) == []
    # a submodule taking a name the __init__ defines itself closes a circle with that __init__
    (pkg / "zoo" / "targets.py").write_text("T = 1\ndef g():\n    from . import ZOO\n    return ZOO\n")
    assert import_circles(pkg) == ["pkg.zoo -> pkg.zoo.targets -> pkg.zoo  "
                                   "(pkg/zoo/__init__.py:1, pkg/zoo/targets.py:3)"]


@pytest.mark.parametrize("module", ["dfid_fmi.zoo", "dfid_fmi.rig", "dfid_fmi.iterate"])
def test_the_real_graph_has_the_init_edges_it_should(module):
    edges = import_graph(SRC).edges
    assert any(dst.startswith(module + ".") for dst in edges[module])        # __init__ -> its submodules
