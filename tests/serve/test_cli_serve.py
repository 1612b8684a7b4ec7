"""``ringfold serve``: loopback by default, the address printed, a light ``--help``, a clean stop."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import urllib.error
import urllib.request

import pytest
from click.testing import CliRunner

from ringfold.cli import main
from ringfold.serve.app import is_loopback

from .common import ServerProcess


@pytest.mark.parametrize("host", ["0.0.0.0", "192.168.1.20", "example.com", "::"])
def test_a_host_other_machines_reach_is_refused_without_allow_remote(host):
    result = CliRunner().invoke(main, ["serve", "--host", host, "--port", "0"])
    assert result.exit_code == 2
    assert f"--host {host} is not a loopback address" in result.output and "--allow-remote" in result.output


def test_loopback_hosts():
    assert all(is_loopback(h) for h in ("127.0.0.1", "127.0.0.2", "localhost", "::1", "[::1]"))
    assert not any(is_loopback(h) for h in ("0.0.0.0", "::", "10.0.0.1", "example.com", ""))


def test_the_command_line_stays_light():
    """``ringfold --help`` lists serve and imports no web framework (the command imports it lazily)."""
    code = ("import sys; from click.testing import CliRunner; from ringfold.cli import main; "
            "out = CliRunner().invoke(main, ['--help']).output; "
            "print(('serve' in out), any(m in sys.modules for m in ('fastapi', 'uvicorn', 'starlette')))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert run.stdout.split() == ["True", "False"]
    help_text = CliRunner().invoke(main, ["serve", "--help"]).output
    assert "--allow-remote" in help_text and "127.0.0.1" in help_text


def test_serve_prints_its_loopback_address_serves_and_stops_on_sigterm():
    server = ServerProcess()
    try:
        assert server.url.startswith("http://127.0.0.1:")
        status = server.wait_warm()
        assert status["warm"] is True and status["warm_error"] is None
        with urllib.request.urlopen(server.url, timeout=30) as response:
            assert b"ringfold designer" in response.read()
        request = urllib.request.Request(server.url + "api/fold", data=json.dumps({"design": {}}).encode(),
                                         headers={"Content-Type": "application/json"})
        with urllib.request.urlopen(request, timeout=60) as response:
            assert json.loads(response.read())["status"] == "completed"
    finally:
        code, stderr = server.stop()
    assert code == -signal.SIGTERM, stderr  # uvicorn re-raises the signal after its graceful shutdown
    assert "Traceback" not in stderr and "numerical kernels warm" in stderr
    with pytest.raises(urllib.error.URLError):
        urllib.request.urlopen(server.url, timeout=5)
