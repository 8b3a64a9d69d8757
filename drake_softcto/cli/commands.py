"""Imports every subcommand module so that each registers itself."""

from drake_softcto.cli import (  # noqa: F401
    benchmark_command,
    contact_command,
    export_command,
    identify_command,
    mpc_command,
    plan_command,
    validate_command,
)
