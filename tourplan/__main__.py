"""`python -m tourplan` is the `tourplan` command."""

from .app.launch import run

run()
