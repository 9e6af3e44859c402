"""``python -m armtune.cli``: the command line."""

from armtune.cli import app

app()
