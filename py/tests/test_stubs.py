"""The type information a checker sees against the package that runs.

The compiled module has its stub, ``invdyn/_invdyn.pyi``; the Python modules
(``invdyn``, ``invdyn.plot``, the estimators, ``Log``, ``run``) are their own stubs (the
package ships ``py.typed``, so a checker reads their annotations). Checked here:

* every name of ``_invdyn.__all__`` is in the stub's ``__all__`` and vice versa, and
  every callable of the stub (functions, classes' methods and constructors) has the
  parameter names, kinds and defaults of ``inspect.signature`` of the compiled object;
  a class has the same public members in the stub as at runtime;
* every name of ``invdyn.__all__`` and ``invdyn.plot.__all__`` exists, names from the
  compiled module are in its stub, and every public callable defined in Python is fully
  annotated (each parameter and the return);
* the Python wrappers take the parameters of the compiled functions they wrap (same
  names and defaults), so the two layers cannot drift apart.
"""

import ast
import inspect
from pathlib import Path

import pytest

import invdyn
import invdyn.plot
from invdyn import _invdyn

STUB = Path(invdyn.__file__).with_name("_invdyn.pyi")
TREE = ast.parse(STUB.read_text())
EMPTY = inspect.Parameter.empty
P = inspect.Parameter


def _stub_all():
    return next(
        ast.literal_eval(n.value)
        for n in TREE.body
        if isinstance(n, ast.Assign) and any(getattr(t, "id", "") == "__all__" for t in n.targets)
    )


def _stub_names():
    names = {}
    for n in TREE.body:
        if isinstance(n, (ast.FunctionDef, ast.ClassDef)):
            names[n.name] = n
        elif isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name):
            names[n.target.id] = n
        elif isinstance(n, ast.Assign):
            for t in n.targets:
                if isinstance(t, ast.Name):
                    names[t.id] = n
    return names


STUBS = _stub_names()


def _default(node):
    """A stub default: `...` (unspecified) or its literal value."""
    if isinstance(node, ast.Constant) and node.value is Ellipsis:
        return Ellipsis
    return ast.literal_eval(node)


def _stub_params(f):
    """[(name, kind, default)] of a stub function, without self / cls."""
    a = f.args
    pos = [(x, P.POSITIONAL_ONLY) for x in a.posonlyargs] + [(x, P.POSITIONAL_OR_KEYWORD) for x in a.args]
    defaults = [None] * (len(pos) - len(a.defaults)) + list(a.defaults)
    out = [(x.arg, kind, EMPTY if d is None else _default(d)) for (x, kind), d in zip(pos, defaults)]
    if a.vararg:
        out.append((a.vararg.arg, P.VAR_POSITIONAL, EMPTY))
    for x, d in zip(a.kwonlyargs, a.kw_defaults):
        out.append((x.arg, P.KEYWORD_ONLY, EMPTY if d is None else _default(d)))
    if a.kwarg:
        out.append((a.kwarg.arg, P.VAR_KEYWORD, EMPTY))
    return [p for p in out if p[0] not in ("self", "cls")]


def _runtime_params(obj):
    sig = inspect.signature(obj)
    return [
        (p.name, p.kind, p.default)
        for p in sig.parameters.values()
        if p.name not in ("self", "cls", "$self", "$cls")
    ]


def _same_signature(stub, runtime, where):
    """Names, kinds and defaults equal; a stub may spell out the keyword options that a
    runtime `**options` takes (`Robot.ik`), each with the default `...`."""
    if runtime and runtime[-1][1] is P.VAR_KEYWORD and (not stub or stub[-1][1] is not P.VAR_KEYWORD):
        spelled = [p for p in stub if p[1] is P.KEYWORD_ONLY and p[2] is Ellipsis]
        stub = [p for p in stub if p not in spelled]
        runtime = runtime[:-1]
    assert [(n, k) for n, k, _ in stub] == [(n, k) for n, k, _ in runtime], where
    for (n, _, want), (_, _, got) in zip(stub, runtime):
        if want is Ellipsis:
            assert got is not EMPTY, (where, n)
        else:
            assert want == got and type(want) is type(got), (where, n, want, got)


def test_stub_all_is_the_compiled_modules():
    assert sorted(_stub_all()) == sorted(_invdyn.__all__)
    for name in _invdyn.__all__:
        assert name in STUBS, name
        assert hasattr(_invdyn, name), name


FUNCTIONS = [n for n in _invdyn.__all__ if isinstance(STUBS.get(n), ast.FunctionDef)]
CLASSES = [
    n for n in _invdyn.__all__ if isinstance(STUBS.get(n), ast.ClassDef) and not n.startswith("Invdyn")
]


def test_the_tables_cover_the_module():
    assert set(FUNCTIONS) == {
        "_config_keys",
        "experiments",
        "read_log",
        "run_experiment",
        "sweeps",
        "sweep_definition",
        "sweep_prepare",
        "sweep_toml_from_json",
    }
    assert set(CLASSES) == {"Robot", "Lwpr", "Sogp", "Spgp", "Gpr", "LearnStep", "SweepPlan"}


@pytest.mark.parametrize("name", FUNCTIONS)
def test_stub_functions_match_the_compiled_ones(name):
    _same_signature(_stub_params(STUBS[name]), _runtime_params(getattr(_invdyn, name)), name)


def _stub_methods(node):
    """The methods of a stub class, its stub bases' included (`_Gp`)."""
    methods = {}
    for c in [node] + [STUBS[b.id] for b in node.bases if isinstance(b, ast.Name) and b.id in STUBS]:
        for f in c.body:
            if isinstance(f, ast.FunctionDef):
                methods.setdefault(f.name, f)
    return methods


@pytest.mark.parametrize("name", CLASSES)
def test_stub_classes_match_the_compiled_ones(name):
    cls = getattr(_invdyn, name)
    methods = _stub_methods(STUBS[name])
    public = {n for n in vars(cls) if not n.startswith("_")}
    assert public == {n for n in methods if not n.startswith("_")}, name
    checked = 0
    for mname, f in methods.items():
        is_property = "property" in {getattr(d, "id", "") for d in f.decorator_list}
        attr = inspect.getattr_static(cls, mname, None)
        if mname == "__new__":
            if name == "LearnStep":  # made by learn_step() only
                continue
            _same_signature(_stub_params(f), _runtime_params(cls), f"{name}()")
            checked += 1
        elif mname.startswith("_"):
            continue
        elif is_property:
            assert not callable(attr) or type(attr).__name__ == "getset_descriptor", (name, mname)
        else:
            _same_signature(_stub_params(f), _runtime_params(getattr(cls, mname)), f"{name}.{mname}")
            checked += 1
    assert checked or name == "LearnStep"


def test_ik_options_in_the_stub_are_the_core_keys():
    f = _stub_methods(STUBS["Robot"])["ik"]
    assert [x.arg for x in f.args.kwonlyargs] == [k for k, *_ in _invdyn._config_keys("ik")]


def test_exception_hierarchy_in_the_stub():
    bases = {n: [ast.unparse(b) for b in STUBS[n].bases] for n in _invdyn.__all__ if n.startswith("Invdyn")}
    assert bases == {
        "InvdynError": ["Exception"],
        "InvdynValueError": ["ValueError", "InvdynError"],
        "InvdynTypeError": ["TypeError", "InvdynError"],
        "InvdynFileNotFoundError": ["FileNotFoundError", "InvdynError"],
    }
    for n, b in bases.items():
        runtime = getattr(_invdyn, n)
        assert [x.__name__ for x in runtime.__bases__] == b, n


# -- the Python layer: its own annotations are the stubs ------------------------------


def _public_callables():
    """(qualified name, object) of every public callable defined in Python."""
    out = []
    for mod, names in ((invdyn, invdyn.__all__), (invdyn.plot, invdyn.plot.__all__)):
        for name in names:
            obj = getattr(mod, name)
            if getattr(_invdyn, name, None) is obj or not callable(obj):
                continue  # compiled: checked against its stub above
            if inspect.isclass(obj):
                if issubclass(obj, BaseException):
                    continue
                out.append((f"{mod.__name__}.{name}", obj.__init__))
                for m, v in vars(obj).items():
                    if m.startswith("_") or isinstance(v, property):
                        continue
                    out.append((f"{mod.__name__}.{name}.{m}", getattr(obj, m)))
                for base in obj.__mro__[1:]:
                    if base.__module__.startswith("invdyn."):
                        for m, v in vars(base).items():
                            if not m.startswith("_") and callable(v) and m not in vars(obj):
                                out.append((f"{mod.__name__}.{name}.{m}", getattr(obj, m)))
            else:
                out.append((f"{mod.__name__}.{name}", obj))
    return out


PY_CALLABLES = _public_callables()


def test_every_public_name_exists():
    for mod in (invdyn, invdyn.plot):
        for name in mod.__all__:
            assert hasattr(mod, name), (mod.__name__, name)
    public = {n for n in vars(invdyn) if not n.startswith("_") and n != "plot"}
    modules = {"annotations", "TYPE_CHECKING", "Any"}
    assert public - modules - set(invdyn.__all__) == set()
    for name in invdyn.__all__:
        obj = getattr(invdyn, name)
        if getattr(_invdyn, name, None) is obj:
            assert name in STUBS, name  # a compiled name re-exported: in the stub


@pytest.mark.parametrize("qualname, fn", PY_CALLABLES, ids=[q for q, _ in PY_CALLABLES])
def test_python_callables_are_fully_annotated(qualname, fn):
    sig = inspect.signature(fn)
    for p in sig.parameters.values():
        if p.name in ("self", "cls"):
            continue
        assert p.annotation is not EMPTY, (qualname, p.name)
    if not qualname.endswith((".Table", ".Log", ".RunResult")) and "__init__" not in fn.__qualname__:
        assert sig.return_annotation is not EMPTY, qualname


def _names_defaults(fn, drop=()):
    return [(n, d) for n, _k, d in _runtime_params(fn) if n not in drop]


@pytest.mark.parametrize("cls", [invdyn.Lwpr, invdyn.Sogp, invdyn.Spgp, invdyn.Gpr])
def test_estimators_take_the_compiled_parameters(cls):
    native = cls._native
    for m in ("load", "from_json", "set_prior"):
        assert _names_defaults(getattr(cls, m)) == _names_defaults(getattr(native, m)), (cls, m)
    # the constructor: the compiled one's, with n_in / n_out optional (scikit-learn)
    own = [(n, d) for n, d in _names_defaults(cls.__init__)]
    compiled = [(n, d) for n, d in _names_defaults(native)]
    assert [n for n, _ in own if n != "n_passes"] == [n for n, _ in compiled]
    assert dict(own)["n_in"] is None and dict(own)["n_out"] is None
    assert {k: v for k, v in own if k not in ("n_in", "n_out", "n_passes")} == {
        k: v for k, v in compiled if k not in ("n_in", "n_out")
    }


def test_wrappers_take_the_compiled_parameters():
    assert _names_defaults(invdyn.read_log) == _names_defaults(_invdyn.read_log)
    run = _names_defaults(invdyn.run)
    assert [n for n, _ in run] == [n for n, _ in _names_defaults(_invdyn.run_experiment)]
    # the compiled function takes every argument (its wrapper holds the defaults)
    assert dict(run)["progress"] is None and dict(run)["seeds"] == 1
