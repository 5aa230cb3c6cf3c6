"""The `ntsmc` command line: one thin click adapter per module, loaded when its command runs.

A command's module (and what it imports) is loaded only when that command is used, so that a short
command such as `ntsmc simulate` does not pay for the imports of every other one.
"""

from __future__ import annotations

import importlib

import click

from ntsmc.errors import WriteError

# command name -> "module:attribute" of its click command, in the order `ntsmc --help` lists them
COMMANDS = {
    "reproduce": "ntsmc.cli.sim:reproduce",
    "simulate": "ntsmc.cli.sim:simulate",
    "report": "ntsmc.cli.report:report",
    "campaign": "ntsmc.cli.campaign:campaign",
    "fmu": "ntsmc.cli.fmu:fmu",
    "cosim": "ntsmc.cli.fmu:cosim",
    "ssp": "ntsmc.cli.ssp:ssp",
    "verify": "ntsmc.cli.verify:verify",
    "gains": "ntsmc.cli.gains:gains",
    "release": "ntsmc.cli.release:release",
}
HIDDEN = ("campaign-summary", "campaign-export", "campaign-rerun")  # deprecated, in ntsmc.cli.campaign.DEPRECATED


class LazyGroup(click.Group):
    """A group whose subcommands are imported when they are looked up."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return list(COMMANDS)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name in HIDDEN:
            from ntsmc.cli.campaign import DEPRECATED  # deferred: a subcommand's modules load when it runs

            return DEPRECATED[cmd_name]
        target = COMMANDS.get(cmd_name)
        if target is None:
            return None
        module, attr = target.split(":")
        return getattr(importlib.import_module(module), attr)

    def invoke(self, ctx: click.Context) -> object:
        """Run the command; an output it could not write (a full disk, an I/O error) is one line and exit 1."""
        try:
            return super().invoke(ctx)
        except WriteError as exc:  # the old file is kept (ntsmc.atomic); the message names the file and why
            raise click.ClickException(str(exc)) from None


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="ntsmc")
def main() -> None:
    """Verified nonsingular terminal sliding-mode controllers (Tran & Kang 2015)."""
