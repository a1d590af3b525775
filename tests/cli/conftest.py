import pytest
from click.testing import CliRunner

from maskgen.cli.main import cli


@pytest.fixture
def run(tmp_path, monkeypatch):
    """Invoke ``maskgen ARGS`` in a temporary folder; returns the click Result."""
    monkeypatch.chdir(tmp_path)
    runner = CliRunner()

    def invoke(*args):
        return runner.invoke(cli, [str(a) for a in args], catch_exceptions=False)

    return invoke
