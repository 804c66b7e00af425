"""Command-line entry points of this area (registered on the `cgda` app)."""
import typer


def register(app: typer.Typer) -> None:
    """Adds this area's commands to `app`."""
