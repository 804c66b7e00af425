"""`python -m modules.console console|echo|hz|pub …`: the same commands as `cgda`, on their own."""
import typer

from modules.console.cli import register

app = typer.Typer(no_args_is_help=True, add_completion=False, help="Console tools of the CGDA system.")
register(app)

if __name__ == "__main__":
    app()
