"""The `ntsmc` command line."""

from __future__ import annotations

import click


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="ntsmc")
def main() -> None:
    """Verified nonsingular terminal sliding-mode controllers (Tran & Kang 2015)."""


# Subcommands live beside the code they drive; one line each.
from ntsmc.cli_sim import reproduce, simulate  # noqa: E402

main.add_command(reproduce)
main.add_command(simulate)

from ntsmc.cli_report import report  # noqa: E402

main.add_command(report)

from ntsmc.cli_campaign import CAMPAIGN_COMMANDS  # noqa: E402

for _cmd in CAMPAIGN_COMMANDS: main.add_command(_cmd)  # noqa: E701

from ntsmc.cli_fmu import cosim, fmu  # noqa: E402

main.add_command(fmu); main.add_command(cosim)  # noqa: E702

from ntsmc.cli_verify import gains, verify  # noqa: E402

main.add_command(verify); main.add_command(gains)  # noqa: E702

from ntsmc.ssp import ssp  # noqa: E402

main.add_command(ssp)
