"""The cached rate sweep (micro.sweeps) on a toy experiment, serial and without FE: the
rates a cache holds are not computed again, chunks are saved as they come, a bad entry
is computed again with a warning, and the key follows the inputs and the code (issue
14). The RVE and two-fibre sweeps through it are tested in test_cache.py, test_rve.py,
test_faults.py and test_scenes.py."""

import json
import logging
from dataclasses import dataclass, field

import numpy as np
import pytest

from micro.io import write_json
from micro.sweeps import SweepEntry, entry_key, run_sweep


@dataclass
class Toy:
    """A rate-indexed result: y = 2 γ̇."""

    gamma_dot: np.ndarray
    y: np.ndarray
    provenance: dict = field(default_factory=dict)

    ARRAYS = ("gamma_dot", "y")

    def save(self, path):
        write_json(path, {"gamma_dot": self.gamma_dot.tolist(), "y": self.y.tolist(), "provenance": self.provenance})

    @classmethod
    def load(cls, path):
        d = json.loads(path.read_text())
        if d["y"] != [2 * g for g in d["gamma_dot"]]:
            raise ValueError("y is not 2 gamma_dot")
        return cls(np.array(d["gamma_dot"]), np.array(d["y"]), d["provenance"])


def _entry(tmp_path, label, calls, fail_at=None, key="k", chunk=2):
    def compute(rates, comm, mesh):
        assert comm is None and mesh is None  # serial, and the entry meshes nothing
        calls.append((label, [float(r) for r in rates]))
        if fail_at is not None and fail_at in rates:
            raise RuntimeError(f"failed at {fail_at}")
        return Toy(np.array(rates, dtype=float), 2 * np.array(rates, dtype=float))

    return SweepEntry(label=label, name=f"toy {label}", key=key, load=Toy.load, compute=compute,
                      path=tmp_path / f"{label}.json", chunk=chunk)


RATES = [0.01, 0.1, 1.0, 10.0, 100.0]


def test_the_cache_holds_what_was_computed_and_only_new_rates_are_run(tmp_path):
    calls = []
    res, info = run_sweep([_entry(tmp_path, "a", calls), _entry(tmp_path, "b", calls)], RATES)
    assert info == {"computed": ["a", "b"], "loaded": [], "rates_computed": {"a": 5, "b": 5}}
    assert [c[1] for c in calls if c[0] == "a"] == [[0.01, 0.1], [1.0, 10.0], [100.0]]  # in chunks of 2
    np.testing.assert_array_equal(res[1].y, 2 * np.array(RATES))
    calls.clear()
    res, info = run_sweep([_entry(tmp_path, "a", calls), _entry(tmp_path, "b", calls)], [100.0, 0.01])
    assert calls == [] and info["loaded"] == ["a", "b"] and info["rates_computed"] == {"a": 0, "b": 0}
    np.testing.assert_array_equal(res[0].gamma_dot, [100.0, 0.01])  # the rates asked for, in their order
    res, info = run_sweep([_entry(tmp_path, "a", calls)], [0.01, 3.0, 100.0])
    assert calls == [("a", [3.0])] and info == {"computed": ["a"], "loaded": [], "rates_computed": {"a": 1}}
    held = Toy.load(tmp_path / "a.json")
    assert held.gamma_dot.tolist() == sorted(RATES + [3.0]) and held.provenance["inputs_key"] == "k"


def test_chunks_are_saved_as_they_come_and_a_failure_resumes_from_them(tmp_path):
    calls = []
    with pytest.raises(RuntimeError, match="failed at 100"):
        run_sweep([_entry(tmp_path, "a", calls, fail_at=100.0)], RATES)
    assert Toy.load(tmp_path / "a.json").gamma_dot.tolist() == RATES[:4]  # the two chunks before the failure
    calls.clear()
    _, info = run_sweep([_entry(tmp_path, "a", calls)], RATES)
    assert calls == [("a", [100.0])] and info["rates_computed"] == {"a": 1}


def test_a_bad_or_foreign_entry_is_computed_again(tmp_path, caplog):
    calls = []
    run_sweep([_entry(tmp_path, "a", calls)], RATES)
    d = json.loads((tmp_path / "a.json").read_text())
    d["y"][0] = 5.0
    (tmp_path / "a.json").write_text(json.dumps(d))
    calls.clear()
    with caplog.at_level(logging.WARNING, logger="micro.sweeps"):
        _, info = run_sweep([_entry(tmp_path, "a", calls)], RATES)
    assert info["computed"] == ["a"] and info["rates_computed"] == {"a": 5}
    assert "toy a: cache file" in caplog.text and "is not usable (y is not 2 gamma_dot)" in caplog.text
    calls.clear()
    _, info = run_sweep([_entry(tmp_path, "a", calls, key="other inputs")], RATES)  # another key: not used
    assert info["rates_computed"] == {"a": 5}
    assert Toy.load(tmp_path / "a.json").provenance["inputs_key"] == "other inputs"  # replaced in place


def test_the_key_follows_the_inputs_and_the_code(monkeypatch):
    import micro.provenance

    k = entry_key({"F_s": 0.01, "mesh": [0.5, 0.02]}, code="micro.rve")
    assert k == entry_key({"mesh": [0.5, 0.02], "F_s": 0.01}, code="micro.rve")  # plain data, key order aside
    assert k != entry_key({"F_s": 0.02, "mesh": [0.5, 0.02]}, code="micro.rve")
    assert k != entry_key({"F_s": 0.01, "mesh": [0.5, 0.02]})  # the inputs alone: a file's name
    assert len(k) == 20 and int(k, 16) >= 0
    monkeypatch.setattr(micro.provenance, "code_digest", lambda entry: "another version of the code")
    assert k != entry_key({"F_s": 0.01, "mesh": [0.5, 0.02]}, code="micro.rve")


def test_bad_arguments_are_refused(tmp_path):
    calls = []
    with pytest.raises(ValueError, match="given twice"):
        run_sweep([_entry(tmp_path, "a", calls), _entry(tmp_path, "a", calls)], RATES)
    with pytest.raises(ValueError, match="group_size must divide the 1 ranks"):
        run_sweep([_entry(tmp_path, "a", calls)], RATES, group_size=2)
    with pytest.raises(ValueError, match="no rates"):
        run_sweep([_entry(tmp_path, "a", calls)], [])
    assert calls == [] and not list(tmp_path.iterdir())
