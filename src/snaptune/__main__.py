"""``python -m snaptune`` runs the command line."""

from .cli import run

run()
