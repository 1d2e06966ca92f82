"""One error hierarchy: every library error is a CfpeekError, input errors are
ValueErrors (exit 2 at the command line), run failures RuntimeErrors (exit 1)."""

import pickle

import pytest

from micro.errors import CfpeekError, DataError, InputError, RunError


def test_library_errors_sit_on_the_two_branches():
    from macro.laws import LawError
    from macro.scene import SceneError
    from micro.calibration import FitError
    from micro.geometry import GeometryError
    from micro.table import TableError

    for cls in (LawError, SceneError, GeometryError, TableError, DataError):
        assert issubclass(cls, InputError) and issubclass(cls, ValueError) and issubclass(cls, CfpeekError), cls
    for cls in (FitError,):
        assert issubclass(cls, RunError) and issubclass(cls, RuntimeError) and issubclass(cls, CfpeekError), cls


def test_fe_errors_are_run_errors():
    pytest.importorskip("dolfinx_solver", reason="needs the FE stack")
    from macro.fe_squeeze import FEConvergenceError
    from micro.ale import MeshMotionError
    from micro.nonlinear import ConvergenceError

    for cls in (ConvergenceError, MeshMotionError, FEConvergenceError):
        assert issubclass(cls, RunError), cls


def test_data_error_names_the_file_and_survives_pickling(tmp_path):
    e = DataError(tmp_path / "melt.csv", "no column 'eta_Pa_s'")
    assert str(e) == f"{tmp_path / 'melt.csv'}: no column 'eta_Pa_s'"
    back = pickle.loads(pickle.dumps(e))  # MPI broadcasts errors between ranks
    assert type(back) is DataError and back.path == e.path and str(back) == str(e)


def test_cli_exits_2_for_a_geometry_error(monkeypatch, capsys):
    """A bad-input error of any module (here a geometry error raised by the run) exits
    with 2 and one line, through the common base class."""
    from macro import cli
    from micro.geometry import GeometryError

    def bad_run(args):
        raise GeometryError("fibres 3 and 7 overlap")

    monkeypatch.setattr(cli, "_run", bad_run)
    assert cli.main(["run", "default"]) == 2
    assert "fibres 3 and 7 overlap" in capsys.readouterr().err


def test_a_missing_file_is_an_input_error_and_a_file_not_found_error(tmp_path):
    """The readers raise MissingFileError: one base class for the CLI (exit 2, the file
    named), and still a FileNotFoundError for callers that catch that."""
    from micro.calibration import read_viscosity_csv
    from micro.errors import MissingFileError
    from micro.table import RheologyTable

    for read, name in ((read_viscosity_csv, "melt.csv"), (RheologyTable.load, "table.h5")):
        with pytest.raises(MissingFileError) as info:
            read(tmp_path / name)
        e = info.value
        assert isinstance(e, InputError) and isinstance(e, FileNotFoundError) and e.path == tmp_path / name
        assert str(tmp_path / name) in str(e)
        back = pickle.loads(pickle.dumps(e))
        assert type(back) is MissingFileError and str(back) == str(e)
