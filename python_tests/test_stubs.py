"""The type stubs (_quadrs.pyi) match the runtime: same public names as __all__, same
function signatures (names, kinds, defaults), same class members; py.typed ships."""

import ast
import inspect
import pathlib

import pytest

import quadrs
from quadrs import _quadrs

PKG = pathlib.Path(quadrs.__file__).parent
STUB = PKG / "_quadrs.pyi"


def _stub_tree():
    return ast.parse(STUB.read_text())


def _stub_top_level():
    names, funcs, classes = set(), {}, {}
    for node in _stub_tree().body:
        if isinstance(node, ast.FunctionDef):
            names.add(node.name)
            funcs[node.name] = node
        elif isinstance(node, ast.ClassDef):
            names.add(node.name)
            classes[node.name] = node
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            if node.target.id == "__version__" or not node.target.id.startswith("_"):
                names.add(node.target.id)
    return names, funcs, classes


def _runtime_public():
    return {n for n in dir(_quadrs) if not n.startswith("_") or n == "__version__"}


def test_py_typed_and_stub_ship_with_the_package():
    assert (PKG / "py.typed").exists()
    assert STUB.exists()


def test_stub_names_equal_all_and_runtime():
    names, _, _ = _stub_top_level()
    assert names == set(quadrs.__all__)
    assert names == _runtime_public()


def _stub_params(fn: ast.FunctionDef):
    """[(name, kind, default)] with defaults evaluated from the stub's literals."""
    a = fn.args
    out = []
    pos = a.posonlyargs + a.args
    defaults = [None] * (len(pos) - len(a.defaults)) + list(a.defaults)
    for arg, d in zip(pos, defaults):
        kind = "POSITIONAL_ONLY" if arg in a.posonlyargs else "POSITIONAL_OR_KEYWORD"
        out.append((arg.arg, kind, ast.literal_eval(d) if d is not None else inspect.Parameter.empty))
    if a.vararg:
        out.append((a.vararg.arg, "VAR_POSITIONAL", inspect.Parameter.empty))
    for arg, d in zip(a.kwonlyargs, a.kw_defaults):
        out.append((arg.arg, "KEYWORD_ONLY", ast.literal_eval(d) if d is not None else inspect.Parameter.empty))
    if a.kwarg:
        out.append((a.kwarg.arg, "VAR_KEYWORD", inspect.Parameter.empty))
    return out


def _runtime_params(obj):
    sig = inspect.signature(obj)
    return [(p.name, p.kind.name, p.default) for p in sig.parameters.values()]


def test_stub_all_literal_equals_package_all():
    for node in _stub_tree().body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "__all__" for t in node.targets):
            assert sorted(ast.literal_eval(node.value)) == sorted(quadrs.__all__)
            break
    else:
        pytest.fail("the stub has no __all__")


def test_function_signatures_match():
    _, funcs, _ = _stub_top_level()
    for name, node in funcs.items():
        assert _stub_params(node) == _runtime_params(getattr(_quadrs, name)), name


def test_class_members_match():
    _, _, classes = _stub_top_level()
    for cname, node in classes.items():
        cls = getattr(_quadrs, cname)
        if issubclass(cls, BaseException):
            continue  # exception classes: no members of their own (test_exception_tree)
        stub_members = {}
        for item in node.body:
            if isinstance(item, ast.FunctionDef):
                decos = {ast.unparse(d) for d in item.decorator_list}
                kind = "property" if "property" in decos or any(d.endswith(".setter") for d in decos) else "method"
                stub_members.setdefault(item.name, kind)
        runtime = {
            n: ("method" if inspect.isroutine(inspect.getattr_static(cls, n)) else "property")
            for n in dir(cls) if not n.startswith("_")
        }
        public_stub = {n: k for n, k in stub_members.items() if not n.startswith("_")}
        assert public_stub == runtime, cname
        # dunder methods the stub promises exist at runtime
        for n in stub_members:
            if n.startswith("__"):
                assert hasattr(cls, n), (cname, n)


def test_exception_tree_matches_the_stub():
    """Every exception class of the stub exists with the stub's bases, in that order, and
    the runtime module has no exception class the stub does not declare."""
    _, _, classes = _stub_top_level()
    stub_exc = {
        name: [ast.unparse(b) for b in node.bases]
        for name, node in classes.items()
        if issubclass(getattr(_quadrs, name), BaseException)
    }
    assert set(stub_exc) == {
        "QuadrsError", "ConfigError", "DimensionError", "SizeLimitError", "SolverError",
        "InternalError",
    }
    for name, bases in stub_exc.items():
        cls = getattr(_quadrs, name)
        assert [b.__name__ for b in cls.__bases__] == bases, name
        assert cls.__module__ == "quadrs", name
        assert cls.__doc__, name
    runtime_exc = {
        n for n in dir(_quadrs)
        if isinstance(getattr(_quadrs, n), type) and issubclass(getattr(_quadrs, n), BaseException)
    }
    assert runtime_exc == set(stub_exc)


def test_constructor_signatures_match():
    _, _, classes = _stub_top_level()
    for cname, node in classes.items():
        new = [i for i in node.body if isinstance(i, ast.FunctionDef) and i.name == "__new__"]
        if not new:
            continue  # not constructible from Python (SimResult)
        stub = [p for p in _stub_params(new[0]) if p[0] != "cls"]
        assert stub == _runtime_params(getattr(_quadrs, cname)), cname


def test_method_signatures_match():
    _, _, classes = _stub_top_level()
    for cname, node in classes.items():
        cls = getattr(_quadrs, cname)
        for item in node.body:
            if (isinstance(item, ast.FunctionDef) and not item.name.startswith("_")
                    and not item.decorator_list):
                stub = [p for p in _stub_params(item) if p[0] != "self"]
                runtime = [p for p in _runtime_params(getattr(cls, item.name)) if p[0] != "self"]
                assert stub == runtime, (cname, item.name)


def test_setters_in_stub_are_writable_at_runtime():
    _, _, classes = _stub_top_level()
    for cname, node in classes.items():
        cls = getattr(_quadrs, cname)
        setters = {
            item.name for item in node.body if isinstance(item, ast.FunctionDef)
            and any(ast.unparse(d).endswith(".setter") for d in item.decorator_list)
        }
        props = {
            item.name for item in node.body if isinstance(item, ast.FunctionDef)
            and any(ast.unparse(d) == "property" for d in item.decorator_list)
        }
        if cname == "SimResult":
            obj = quadrs.simulate("open_loop", duration=0.1)
        elif cname == "BoundResult":
            obj = quadrs.ultimate_bound("lqr", [0.01], duration=2.0, settle=1.0)
        elif cname == "EnvelopeResult":
            obj = quadrs.envelope("lqr", starts=1, corners=False, duration=6.0)
        elif cname == "Mpc":
            obj = cls(horizon=3)
        else:
            obj = cls()
        for name in props:
            value = getattr(obj, name)
            if name in setters:
                setattr(obj, name, value)
            else:
                with pytest.raises(AttributeError):
                    setattr(obj, name, value)


def test_stubtest():
    """mypy.stubtest (scripts/test_all.sh installs mypy: a missing one fails here)."""
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "mypy.stubtest", "quadrs._quadrs"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
