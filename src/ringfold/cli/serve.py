"""``ringfold serve``: start the interactive ring designer on this machine.

Contract: bind the address (loopback by default; any other host only with
``--allow-remote``), print it on stdout, and run :mod:`ringfold.serve` until Ctrl-C.
Opens no browser. The web framework is imported inside the command, so ``ringfold
--help`` stays light.
"""

from __future__ import annotations

import click

__all__ = ["serve"]


@click.command()
@click.option("--host", default="127.0.0.1",
              help="Address to listen on. Only loopback addresses unless --allow-remote is given.")
@click.option("--port", type=click.IntRange(0, 65535), default=8000,
              help="Port to listen on (0: any free port; the address printed says which).")
@click.option("--allow-remote", is_flag=True,
              help="Allow a host that other machines can reach (the designer has no authentication).")
@click.option("--log-level", type=click.Choice(["warning", "info", "debug"]), default="info",
              help="Server log level (logs go to stderr).")
def serve(host, port, allow_remote, log_level):
    """Start the interactive ring designer and print its address (opens nothing).

    Example: ringfold serve --port 8000, then open http://127.0.0.1:8000/
    """
    import logging

    from ..serve.app import LOOPBACK_HOSTS, ServeSettings, address_of, bind, create_app, host_header, is_loopback
    from ..serve.app import serve as run

    remote = not is_loopback(host)
    if remote and not allow_remote:
        raise click.UsageError(f"--host {host} is not a loopback address: anyone who can reach it could use the "
                               "designer (it has no authentication); add --allow-remote to serve it anyway, or use "
                               "--host 127.0.0.1")
    try:
        sock = bind(host.strip("[]"), port)
    except OSError as exc:
        raise click.UsageError(f"cannot listen on {host}:{port}: {exc.strerror or exc}") from None
    logging.basicConfig(level=getattr(logging, log_level.upper()), format="%(asctime)s %(name)s: %(message)s")
    # the Host header must name this server (a foreign page reaching it by DNS rebinding names its own)
    settings = ServeSettings(allowed_hosts=("*",) if remote else (*LOOPBACK_HOSTS, host_header(host)))
    click.echo(f"ringfold designer at {address_of(sock)} (Ctrl-C to stop)")
    if remote:
        click.echo("warning: reachable from other machines (--allow-remote); the designer has no authentication",
                   err=True)
    run(create_app(settings), sock, log_level="warning" if log_level == "info" else log_level)
