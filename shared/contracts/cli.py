"""`cgda schema list | show NAME`: the messages on the wire with their fields, types and units (the
`ros2 interface list / show` habit), read from the same classes the codec checks samples against."""
from __future__ import annotations

from typing import Annotated

import typer

schema = typer.Typer(no_args_is_help=True, help="Message schemas: their fields, types and units.")


def _first_line(cls: type) -> str:
    return (cls.__doc__ or "").strip().splitlines()[0] if cls.__doc__ else ""


@schema.command("list")
def list_schemas() -> None:
    """Every schema, `name/version`, with what it is."""
    from shared.contracts import schemas

    found = schemas()
    width = max(map(len, found))
    for name in sorted(found):
        typer.echo(f"{name:<{width}}  {_first_line(found[name])}".rstrip())


@schema.command("show")
def show(name: Annotated[str, typer.Argument(help="e.g. cgda.JointState, or cgda.JointState/1")]) -> None:
    """Fields, types, units and defaults of one schema (its newest version unless one is given)."""
    from shared.bus.codec import describe
    from shared.contracts import schemas

    found = schemas()
    versions = sorted((s for s in found if s == name or s.rpartition("/")[0] == name),
                      key=lambda s: int(s.rpartition("/")[2]))
    if not versions:
        typer.echo(f"cgda: no schema {name!r}; `cgda schema list` shows them", err=True)
        raise typer.Exit(1)
    cls = found[versions[-1]]
    typer.echo(f"{versions[-1]}: {_first_line(cls)}")
    rows = [("field", "type", "unit", "default", ""), *((f.name, f.type, f.unit, f.default, f.what)
                                                        for f in describe(cls))]
    widths = [max(len(r[i]) for r in rows) for i in range(4)]
    for row in rows:
        typer.echo("  " + "  ".join(c.ljust(w) for c, w in zip(row, widths)) + f"  {row[4]}".rstrip())
