"""A user's type checker sees the installed package: mypy, run on a user's file from a folder
outside the repository, resolves flexarm through the README's install (a strict editable one,
setup.cfg), passes the README's Python API and flags a wrong argument type. The public API is
annotated, RunSpec's constructor for type checkers matches its fields, and the install carries
every module of the repository and py.typed."""

import ast
import dataclasses
import importlib.util
import inspect
import re
import subprocess
import sys
from importlib import resources
from pathlib import Path

import pytest

import flexarm
from flexarm import arm, compare, fem, modal, multibody
from flexarm.arm import Formulation, Response, RunSpec, cases, spec
from flexarm.compare import measures, studies

if sys.version_info >= (3, 11):
    import tomllib
else:                                   # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()

#: Calls with a wrong argument type, each with the parameter mypy must name.
WRONG = {'RunSpec("case3", n_modes="eight")': '"n_modes" to "RunSpec"',
         'modal.solve("case3", dt="x")': '"dt" to "solve"',
         'fem.frequencies(cases.get("case5"), t="0.5")': '"t" to "frequencies"',
         'sweep([RunSpec("case5")], workers="2")': '"workers" to "sweep"',
         'RunSpec(3.0)': '"RunSpec" has incompatible type "float"'}

#: The functions of the README's and docs/usage.md's API: each parameter and the return annotated.
PUBLIC = [flexarm.run, modal.solve, modal.frequencies, modal.run, fem.solve, fem.frequencies, fem.run,
          multibody.solve, multibody.run, compare.sweep, compare.planned, measures.errors, measures.peaks,
          measures.rest_time, measures.on_common_grid, studies.convergence, cases.get, cases.load, cases.names,
          cases.to_dict, cases.from_dict, Formulation.parse, Response.to_csv, Response.from_csv, RunSpec.to_dict,
          RunSpec.from_dict, RunSpec.scheme, arm.Case.with_options]


def _readme_api():
    """The README's "Python API in ten lines" block."""
    section = README[README.index("## The Python API in ten lines"):]
    return re.search(r"<!-- runnable -->\n```python\n(.*?)\n```", section, re.S).group(1)


def _mypy(folder, *files):
    """mypy --strict on ``files`` in ``folder``, by this interpreter's mypy; its output lines."""
    (folder / "mypy.ini").write_text("[mypy]\nstrict = True\n")        # the user's, not the repository's
    p = subprocess.run([sys.executable, "-m", "mypy", "--config-file", "mypy.ini", *files], cwd=folder,
                       capture_output=True, text=True, timeout=600)
    assert p.returncode in (0, 1), p.stdout + p.stderr               # 2: mypy itself failed
    return p.stdout.splitlines()


def test_a_users_mypy_passes_the_readme_api_and_flags_wrong_types(tmp_path):
    assert not tmp_path.resolve().is_relative_to(ROOT)               # the installed package is what resolves
    (tmp_path / "readme_api.py").write_text(_readme_api() + "\n")
    head = "from flexarm import fem, modal\nfrom flexarm.arm import RunSpec, cases\nfrom flexarm.compare import sweep\n"
    (tmp_path / "wrong.py").write_text(head + "".join(f"{call}\n" for call in WRONG))
    out = _mypy(tmp_path, "readme_api.py", "wrong.py")
    assert not [line for line in out if line.startswith("readme_api.py")], "\n".join(out)
    errors = [line for line in out if line.startswith("wrong.py")]
    for line, (call, named) in enumerate(WRONG.items(), head.count("\n") + 1):
        flagged = [e for e in errors if e.startswith(f"wrong.py:{line}: error:")]
        assert flagged and named in flagged[0] and "[arg-type]" in flagged[0], (call, "\n".join(out))
    assert len(errors) == len(WRONG), "\n".join(out)


def test_the_public_api_is_annotated():
    for function in PUBLIC:
        signature = inspect.signature(function)
        bare = [name for name, p in signature.parameters.items()
                if p.annotation is inspect.Parameter.empty and name not in ("self", "cls")]
        assert not bare, f"{function.__qualname__}: {bare} without annotation"
        assert signature.return_annotation is not inspect.Signature.empty, function.__qualname__


def _declared_init():
    """The parameters (name, default source) of the __init__ that spec.py declares to type checkers."""
    tree = ast.parse(Path(spec.__file__).read_text())
    runspec = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "RunSpec")
    block = next(n for n in runspec.body if isinstance(n, ast.If) and ast.unparse(n.test) == "TYPE_CHECKING")
    init = next(n for n in block.body if isinstance(n, ast.FunctionDef) and n.name == "__init__")
    names = [a.arg for a in init.args.args[1:]]
    defaults = [None] * (len(names) - len(init.args.defaults)) + [ast.unparse(d) for d in init.args.defaults]
    return list(zip(names, defaults))


def test_runspecs_constructor_for_type_checkers_is_its_fields():
    declared = _declared_init()
    fields = dataclasses.fields(RunSpec)
    assert [name for name, _ in declared] == [f.name for f in fields]
    for (name, default), f in zip(declared, fields):
        if f.default is dataclasses.MISSING:
            assert default is None, name
        else:
            assert eval(default, vars(spec)) == f.default, name


def _mapped_folders():
    """pyproject.toml's package-dir: each package of flexarm and its folder in the repository."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    return {package: ROOT / config["package-dir"][package] for package in config["packages"]}


def test_the_install_has_every_module_of_the_repository():
    """A strict editable install links the files it found when it ran: a module added since then
    is missing until the install command is run again."""
    for package, folder in _mapped_folders().items():
        installed = Path(importlib.util.find_spec(package).submodule_search_locations[0])
        missing = sorted(p.name for p in folder.glob("*.py") if not (installed / p.name).exists())
        assert not missing, (f"{package} lacks {missing}: run the README's install again "
                             f"(pip install -e \".[test,dask,exudyn]\") to link new modules")
        unlisted = sorted(str(p.parent.relative_to(ROOT)) for p in folder.glob("*/__init__.py")
                          if f"{package}.{p.parent.name}" not in _mapped_folders())
        assert not unlisted, f"packages not in pyproject.toml's [tool.setuptools] packages: {unlisted}"


def test_py_typed_is_installed():
    assert (resources.files("flexarm") / "py.typed").is_file()


class _TextPath:
    """An os.PathLike that is not a pathlib.Path."""

    def __init__(self, path, text=True):
        self.path, self.text = path, text

    def __fspath__(self):
        return str(self.path) if self.text else str(self.path).encode()


def test_a_case_file_is_any_path_like_of_text(tmp_path):
    example = ROOT / "examples" / "custom_case.toml"
    assert cases.get(_TextPath(example)) == cases.load(_TextPath(example)) == cases.load(example)
    assert RunSpec(_TextPath(example)).case == cases.load(example)
    for call in (cases.get, cases.load):
        with pytest.raises(arm.ParameterError, match="case"):
            call(_TextPath(example, text=False))


def test_a_response_without_its_runspec_has_no_rest_time():
    r = flexarm.run(RunSpec("case5", "fem", n_elements=2, dt=0.01))
    bare = dataclasses.replace(r, params=None)
    assert measures.errors(bare, r)["tip"] == 0.0                 # the whole run needs no spec
    with pytest.raises(arm.ParameterError, match="response.params"):
        measures.errors(r, bare, "free")
