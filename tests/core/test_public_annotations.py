"""Every public callable of the core API carries type annotations (issue 14).

The public API is what ``core.__all__``, ``core.tessellation.__all__`` and
``core.formula.__all__`` name. For each function there, and for each class there with its
``__init__`` and its public methods and properties (those defined in the project, walked through
the class's project bases), every parameter but ``self``/``cls`` and the return must be
annotated. The assertion message lists what is missing, file by file.
"""

import inspect
import pathlib

import core
import core.formula
import core.tessellation

ROOT = pathlib.Path(core.__file__).resolve().parent.parent
PUBLIC_MODULES = (core, core.tessellation, core.formula)


def _public_objects():
    """(name, object) of every entry of the public modules' ``__all__``, each object once."""
    seen, found = set(), []
    for module in PUBLIC_MODULES:
        for name in module.__all__:
            obj = getattr(module, name)
            if id(obj) not in seen:
                seen.add(id(obj))
                found.append((f"{module.__name__}.{name}", obj))
    return found


def _is_project(obj):
    """Whether a class or function is defined in the project's ``core`` package."""
    return (getattr(obj, "__module__", None) or "").split(".")[0] == "core"


def _members(cls):
    """(qualified name, function, defining class) of ``cls``'s ``__init__``, methods, properties.

    Public methods and property getters, over the class's bases defined in the project, each
    name at its nearest definition.
    """
    found, names = [], set()
    for base in cls.__mro__:
        if not _is_project(base):
            continue
        for name, attr in vars(base).items():
            if (name.startswith("_") and name != "__init__") or name in names:
                continue
            if isinstance(attr, staticmethod | classmethod):
                attr = attr.__func__
            elif isinstance(attr, property):
                attr = attr.fget
            if inspect.isfunction(attr):
                names.add(name)
                found.append((f"{base.__name__}.{name}", attr, base))
    return found


def _missing(function, *, method):
    """Names of the unannotated parameters of ``function`` and ``'return'`` if it lacks one."""
    signature = inspect.signature(function)
    missing = [
        name
        for index, (name, parameter) in enumerate(signature.parameters.items())
        if parameter.annotation is inspect.Parameter.empty
        and not (method and index == 0 and name in ("self", "cls"))
    ]
    if signature.return_annotation is inspect.Signature.empty:
        missing.append("return")
    return missing


def _source(obj):
    """The file defining ``obj``, relative to the repository root."""
    return pathlib.Path(inspect.getsourcefile(obj)).resolve().relative_to(ROOT).as_posix()


def _unannotated():
    """{file: [description of each public callable missing annotations]}."""
    report, checked = {}, set()
    for public_name, obj in _public_objects():
        if inspect.isfunction(obj) and _is_project(obj):
            entries = [(public_name, obj, obj, False)]
        elif inspect.isclass(obj) and _is_project(obj):
            entries = [(name, fn, base, True) for name, fn, base in _members(obj)]
        else:
            continue  # constants, mappings and modules have no signature to annotate
        for name, function, owner, method in entries:
            if name in checked:
                continue
            checked.add(name)
            missing = _missing(function, method=method)
            if missing:
                report.setdefault(_source(owner), []).append(f"{name} ({', '.join(missing)})")
    return report


def test_the_walk_sees_the_public_api():
    """The walk reaches the constructors and methods the contract names (no vacuous pass)."""
    names = {
        name for _, obj in _public_objects() if inspect.isclass(obj) for name, *_ in _members(obj)
    }
    for expected in ("Sphere.__init__", "Surface.intersect", "Rays.__init__", "PolyMesh.__init__"):
        assert expected in names
    assert any(name == "core.tessellation.tessellate" for name, _ in _public_objects())


def test_every_public_callable_is_annotated():
    """Every parameter and return of the public API is annotated; the message lists the gaps."""
    report = _unannotated()
    lines = [f"{path}: {entry}" for path in sorted(report) for entry in sorted(report[path])]
    count = len(lines)
    assert not lines, f"{count} public callables lack annotations:\n" + "\n".join(lines)
