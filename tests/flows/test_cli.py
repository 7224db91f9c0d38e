"""The psag command line: help lists the commands; stages lists the pipeline in order."""
import subprocess
import sys

from psag import cli


def test_help_lists_the_commands():
    out = subprocess.run([sys.executable, "-m", "psag.cli", "--help"], capture_output=True, text=True)
    assert out.returncode == 0
    for command in ("run", "batch", "dashboard", "serve", "stages", "ingest"):
        assert command in out.stdout


def test_stages_lists_the_pipeline_in_order(capsys):
    assert cli.main(["stages"]) == 0
    lines = capsys.readouterr().out.splitlines()
    names = [line.split()[0] for line in lines]
    assert names == ["corpus", "shapes", "vision", "perceive", "depth", "graph", "ground", "transfer", "execute",
                     "evaluate", "report"]
    assert all(line.endswith("ready") for line in lines)   # every stage of the design is built


def test_usage_errors_exit_2(capsys, monkeypatch):
    from psag import stages
    monkeypatch.setattr(stages, "PIPELINE", {"corpus": "psag.corpus.stage"})
    monkeypatch.setattr(stages, "PLANNED", ("report",))
    assert cli.main(["run", "report"]) == 2
    assert "stage 'report' does not exist yet (existing: corpus)" in capsys.readouterr().err
    assert cli.main(["run", "cook"]) == 2
    assert "unknown stage 'cook'" in capsys.readouterr().err
