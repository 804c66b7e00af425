"""The layout's rules, read from the code: modules talk through `shared/` only, contracts stay light,
and the README's key table is the code's."""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

from shared.contracts import keys

ROOT = Path(__file__).resolve().parents[1]
COMPOSITION_ROOT = ROOT / "modules" / "cli.py"


def _imports(path: Path, root: Path) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in a file, relative ones resolved."""
    package = ".".join(path.relative_to(root).with_suffix("").parts[:-1])
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package if node.level else ""
            target = ".".join(p for p in (base, node.module) if p)
            found += [(node.lineno, f"{target}.{a.name}" if node.module is None else target) for a in node.names]
    return found


def violations(root: Path = ROOT) -> list[str]:
    """`file:line: what` for each import of a module by shared/ or by another module; the
    composition root `modules/cli.py` is the one file allowed to import the modules' CLIs."""
    out = []
    for path in sorted([*(root / "modules").rglob("*.py"), *(root / "shared").rglob("*.py")]):
        rel = path.relative_to(root)
        if rel == COMPOSITION_ROOT.relative_to(ROOT):
            continue
        own = ".".join(rel.parts[:2]) if rel.parts[0] == "modules" and len(rel.parts) > 2 else None
        for line, name in _imports(path, root):
            if name != "modules" and not name.startswith("modules."):
                continue
            if own is None or not (name == own or name.startswith(own + ".")):
                who = "shared/ imports a module" if rel.parts[0] == "shared" else "a module imports another"
                out.append(f"{rel}:{line}: {who}: {name}")
    return out


def test_no_module_imports_another_and_shared_imports_no_module() -> None:
    assert violations() == []


def test_the_check_names_each_violation_with_its_line(tmp_path: Path) -> None:
    files = {"modules/recorder/ok.py": "from modules.recorder import dump\nfrom .dump import x\n",
             "modules/recorder/bad.py": "import os\nfrom modules.dart_sim import module\nfrom ..console import repl\n",
             "shared/lib.py": "import numpy\n\nimport modules\n",
             "modules/cli.py": "import modules.console.cli\n"}
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    assert violations(tmp_path) == ["modules/recorder/bad.py:2: a module imports another: modules.dart_sim",
                                    "modules/recorder/bad.py:3: a module imports another: modules.console",
                                    "shared/lib.py:3: shared/ imports a module: modules"]


def test_contracts_import_without_dartpy_opencv_or_canopen() -> None:
    code = ("import sys, shared.contracts, shared.scene; "
            "print(sorted(m for m in ('dartpy', 'cv2', 'canopen', 'matplotlib', 'scipy') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_readme_key_table_is_the_code_table() -> None:
    readme = (ROOT / "README.md").read_text()
    rows = [line for line in readme.splitlines() if line.startswith("| `")]
    documented = {line.split("`")[1] for line in rows}
    assert {k.pattern for k in keys.TABLE} <= documented, "keys in shared/contracts/keys.py missing from the README"
    for k in keys.TABLE:
        row = next(line for line in rows if line.split("`")[1] == k.pattern)
        assert k.schema in row, f"README row for {k.pattern} does not say it carries {k.schema}"
