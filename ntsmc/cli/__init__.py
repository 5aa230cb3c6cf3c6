"""The `ntsmc` command line."""

from __future__ import annotations

import click


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="ntsmc")
def main() -> None:
    """Verified nonsingular terminal sliding-mode controllers (Tran & Kang 2015)."""


# Subcommands live beside the code they drive; each module is a thin adapter.
from ntsmc.cli.campaign import CAMPAIGN_COMMANDS  # noqa: E402
from ntsmc.cli.fmu import cosim, fmu  # noqa: E402
from ntsmc.cli.gains import gains  # noqa: E402
from ntsmc.cli.report import report  # noqa: E402
from ntsmc.cli.sim import reproduce, simulate  # noqa: E402
from ntsmc.cli.ssp import ssp  # noqa: E402
from ntsmc.cli.verify import verify  # noqa: E402

for _cmd in (reproduce, simulate, report, *CAMPAIGN_COMMANDS, fmu, cosim, ssp, verify, gains):
    main.add_command(_cmd)
