"""`python -m modules.supervisor APP.yaml`: the same as `cgda run APP.yaml`."""
import typer

from modules.supervisor.cli import run

app = typer.Typer(add_completion=False)
app.command()(run)

if __name__ == "__main__":
    app()
