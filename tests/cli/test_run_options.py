"""What a run command line asks for and keeps: a preset shortened with --set shaking.duration
(its MSD times beyond the run dropped with a warning), --no-analyze kept by a resume."""

import types

import pytest

from taichigran.cli import common, main
from taichigran.errors import InputError
from taichigran.run.plan import Plan


def test_a_shortened_preset_drops_its_msd_times_beyond_the_run_with_one_warning(capsys):
    cfg = common.load_preset_with_overrides("quick", ["shaking.duration=0.02"])
    assert list(cfg.output.msd_waiting_times) == [0.0]
    assert list(cfg.output.msd_per_particle_lags) == [0.01]
    Plan.from_config(cfg)  # a valid schedule
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "warning" in err[0]
    assert "output.msd_waiting_times 0.1, 0.3 s" in err[0] and "output.msd_per_particle_lags 0.1 s" in err[0]


def test_waiting_times_the_user_set_beyond_the_run_stay_errors(capsys):
    cfg = common.load_preset_with_overrides("quick", ["shaking.duration=0.02", "output.msd_waiting_times=[0.0, 0.1]"])
    assert list(cfg.output.msd_waiting_times) == [0.0, 0.1]
    with pytest.raises(InputError, match="output.msd_waiting_times has 0.1 s, beyond shaking.duration"):
        Plan.from_config(cfg)
    assert main(["info", "quick", "--set", "shaking.duration=0.02", "--set", "output.msd_waiting_times=[0.1]"]) == 2


def test_the_unshortened_preset_is_unchanged(capsys):
    cfg = common.load_preset_with_overrides("quick", ["shaking.amplitude=2e-5"])
    assert list(cfg.output.msd_waiting_times) == [0.0, 0.1, 0.3]
    assert capsys.readouterr().err == ""


class FakeRun:
    """Run.create / Run.resume without a simulation: records the config and ends as done."""

    created = None

    def __init__(self, cfg):
        self.cfg = cfg

    @classmethod
    def create(cls, cfg, out, **kw):
        FakeRun.created = cfg
        return cls(cfg)

    @classmethod
    def resume(cls, directory, **kw):
        return cls(FakeRun.created)

    def execute(self):
        return types.SimpleNamespace(status="done", directory="runs/x", message="done")


@pytest.mark.parametrize("resume_args, analyzed", [([], False), (["--analyze"], True), (["--no-analyze"], False)])
def test_resume_does_what_the_run_was_started_with(monkeypatch, tmp_path, resume_args, analyzed):
    from taichigran.cli import run as run_cmd
    from taichigran.run import runner

    monkeypatch.setattr(runner, "Run", FakeRun)
    calls = []
    monkeypatch.setattr(run_cmd, "analyze_after_run", lambda directory, quiet=False: calls.append(directory))
    assert main(["run", "quick", "--no-analyze", "--quiet", "--out", str(tmp_path / "r")]) == 0
    assert FakeRun.created.output.analyze is False and "analyze = false" in FakeRun.created.to_toml()
    assert calls == []
    assert main(["resume", str(tmp_path / "r"), "--quiet", *resume_args]) == 0
    assert calls == (["runs/x"] if analyzed else [])
    assert main(["run", "quick", "--quiet", "--out", str(tmp_path / "r")]) == 0  # the default: analyze
    assert calls[-1:] == ["runs/x"]
