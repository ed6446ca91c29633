"""``python -m mecanum`` runs the CLI."""

from .cli import run

run()
