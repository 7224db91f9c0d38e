"""`psag serve`: the batch flow as a Prefect deployment whose parameters the dashboard can set."""
import inspect

from flows import commands
from flows.batch import batch_flow
from psag import cli


def test_the_deployment_runs_the_batch_flow_with_settable_parameters(tmp_path):
    params = tmp_path / "params.yaml"
    dep = commands.batch_deployment(profile="ci", dask="local", workers=2, params_path=str(params))
    assert dep.name == commands.DEPLOYMENT and dep.flow_name == "batch"
    assert dep.parameters == {"profile": "ci", "params_path": str(params), "root": str(commands.prefect_env.ROOT),
                              "dask": "local", "workers": 2}
    # every flow parameter can be set for a run from the dashboard (its form is this schema)
    schema = dep._parameter_openapi_schema.model_dump()["properties"]
    assert set(schema) == set(inspect.signature(batch_flow.fn).parameters)
    assert dep.entrypoint == "flows.batch.batch_flow"


def test_serve_without_a_server_names_the_dashboard(monkeypatch, capsys):
    monkeypatch.delenv("PREFECT_API_URL", raising=False)
    assert cli.main(["serve", "--profile", "ci"]) == 2
    assert "start `psag dashboard` first" in capsys.readouterr().err
    assert cli.main(["serve", "--dask", "gpu"]) == 2
    assert "'gpu'" in capsys.readouterr().err
