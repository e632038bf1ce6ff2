"""The public API is documented: every exported name, method and property has a docstring,
and the stub file declares every public name of the extension."""

import ast
import inspect
import pathlib

import ftfof
import ftfof._ftfof as ext

STUB = pathlib.Path(ftfof.__file__).with_name("_ftfof.pyi")


def public(obj):
    return [n for n in dir(obj) if not n.startswith("_")]


def test_every_public_name_has_a_docstring():
    missing = []
    for name in ftfof.__all__:
        if name == "__version__":
            continue
        obj = getattr(ftfof, name)
        if not (obj.__doc__ or "").strip():
            missing.append(name)
        if inspect.isclass(obj) and not issubclass(obj, BaseException):
            for m in public(obj):
                if not (getattr(obj, m).__doc__ or "").strip():
                    missing.append(f"{name}.{m}")
    assert missing == []


def test_the_stub_declares_every_public_name():
    tree = ast.parse(STUB.read_text())
    declared = {n.name for n in tree.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}
    members = {
        n.name: {m.name for m in n.body if isinstance(m, ast.FunctionDef)}
        for n in tree.body if isinstance(n, ast.ClassDef)
    }
    for name in public(ext):
        obj = getattr(ext, name)
        assert name in declared, name
        if inspect.isclass(obj) and not issubclass(obj, BaseException):
            assert set(public(obj)) <= members[name], (name, set(public(obj)) - members[name])
