"""`ntsmc release DIR`: the release bundle (ntsmc.release)."""

from __future__ import annotations

import json
from pathlib import Path

import click

from ntsmc.cli.options import OutputConsole, PathArg, check_output_dir, usage_error
from ntsmc.fmt import size

console = OutputConsole()
err_console = OutputConsole(stderr=True)


@click.command("release")
@click.argument("directory", metavar="DIR", type=PathArg(file_okay=False, path_type=Path))
@click.option("--json", "as_json", is_flag=True, help="Print the bundle's manifest summary as one JSON object.")
def release(directory: Path, as_json: bool) -> None:
    """Write the release bundle into DIR: every FMU with its page and gain certificate, the closed-loop SSP,
    the index, manifest.json and SHA256SUMS.

    DIR must be new, empty, or a previous bundle (its manifest.json lists every file in it), which is
    replaced; a file of anyone else's in DIR refuses the run. Progress goes to stderr."""
    from ntsmc.release import BundleError, build_bundle, bundle_tree  # here: fmpy, matplotlib and the report's imports

    check_output_dir(directory, option="DIR")
    try:
        manifest = build_bundle(directory, progress=lambda msg: err_console.print(msg, highlight=False))
    except BundleError as exc:
        raise usage_error(exc) from None
    except FileNotFoundError as exc:  # an FMU that is not built: the build's own message
        raise click.ClickException(str(exc)) from None
    if as_json:
        summary = {
            "directory": str(directory),
            "files": len(manifest["files"]),
            "total_size": manifest["total_size"],
            "fmus": [
                {k: f[k] for k in ("file", "fmi_version", "platforms", "size", "sha256")}
                | {"certified": None if f["certificate"] is None else f["certificate"]["passed"]}
                for f in manifest["fmus"]
            ],
            "ssp": manifest["ssp"]["file"],
            "manifest": "manifest.json",
            "sums": "SHA256SUMS",
        }
        click.echo(json.dumps(summary, indent=1))
        return
    console.print(bundle_tree(manifest, str(directory)), highlight=False, end="")
    console.print(
        f"{len(manifest['fmus'])} FMUs, {len(manifest['files'])} files, {size(manifest['total_size'])}; "
        f"check with: cd {directory} && sha256sum -c SHA256SUMS",
        highlight=False,
    )
