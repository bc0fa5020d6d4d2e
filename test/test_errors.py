"""The error hierarchy: every error a package of this project raises on purpose is a StmotError (the command line
prints it as one line, exit code 2), and the base module's errors say what they are for."""
from __future__ import annotations

import importlib
import inspect
import pkgutil
from pathlib import Path

import pytest

import msg_adapters
import stmot_ros
from stmot_ros.cli import main
from stmot_ros.errors import ConfigError, DatasetError, EvaluationError, ImageError, OutputError, StmotError

# Exceptions that are not errors: documented control flow, caught where they are raised
NOT_ERRORS = {"stmot_ros.replay.errors.Stopped"}


def _project_exceptions() -> dict[str, type[BaseException]]:
    """Every exception class defined in a module of stmot_ros or msg_adapters (by qualified name)."""
    found: dict[str, type[BaseException]] = {}
    for package in (stmot_ros, msg_adapters):
        names = [package.__name__] + [m.name for m in pkgutil.walk_packages(package.__path__, package.__name__ + ".")]
        for name in names:
            module = importlib.import_module(name)
            for obj in vars(module).values():
                if inspect.isclass(obj) and issubclass(obj, BaseException) and obj.__module__ == name:
                    found[f"{name}.{obj.__qualname__}"] = obj
    return found


def test_every_public_project_error_is_a_stmot_error() -> None:
    found = _project_exceptions()
    assert {"stmot_ros.errors.StmotError", "stmot_ros.bags.errors.BagError", "stmot_ros.replay.errors.ReplayError",
            "stmot_ros.synth.errors.SynthError", "msg_adapters.errors.AdapterError"} <= set(found)
    public = {n: c for n, c in found.items() if not c.__name__.startswith("_") and n not in NOT_ERRORS}
    strays = sorted(n for n, c in public.items() if not issubclass(c, StmotError))
    assert strays == [], f"errors that the command line would show as a traceback: {strays}"
    for name in NOT_ERRORS:
        assert name in found and not issubclass(found[name], StmotError), name


def test_base_errors_and_their_second_bases() -> None:
    for cls in (ConfigError, DatasetError, EvaluationError, ImageError, OutputError):
        assert issubclass(cls, StmotError) and cls.__doc__
    assert issubclass(ConfigError, ValueError)  # raised where a ValueError is what callers expect
    assert issubclass(ImageError, DatasetError)  # a damaged image is a problem of the data set
    assert not issubclass(OutputError, DatasetError) and not issubclass(StmotError, OSError)
    assert str(OutputError("/x/r.txt: cannot write results: No space left on device")).startswith("/x/r.txt:")


@pytest.mark.parametrize("error", [DatasetError, ImageError, OutputError, ConfigError, EvaluationError])
def test_the_command_line_prints_any_of_them_as_one_line(error: type[StmotError], tmp_path: Path,
                                                         monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    import stmot_ros.commands.tracking as tracking

    def fail(_args: object) -> int:
        raise error(f"{tmp_path}/f.txt:3: what is wrong")

    monkeypatch.setattr(tracking, "cmd_track", fail)
    assert main(["track", str(tmp_path), "-o", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err == f"stmot track: error: {tmp_path}/f.txt:3: what is wrong\n"
