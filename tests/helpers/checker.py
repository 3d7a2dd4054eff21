"""The FMU Compliance Checker (a C host): $FMUCHECK, else fmuCheck.linux64 on PATH, else the workplace's
shared tools beside the checkout (../shared/tools/fmucheck/), as .ci/run finds it, or beside the folder of
worktrees the checkout is one of (../../shared/tools/fmucheck/)."""

import os
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
_SHARED = next(
    (p for p in (r / "shared" / "tools" / "fmucheck" / "fmuCheck.linux64" for r in ROOT.parents[:2]) if p.is_file()),
    ROOT.parent / "shared" / "tools" / "fmucheck" / "fmuCheck.linux64",
)

CHECKER = (
    os.environ.get("FMUCHECK")
    or shutil.which("fmuCheck.linux64")
    or (str(_SHARED) if os.access(_SHARED, os.X_OK) else None)
)
needs_checker = pytest.mark.skipif(
    not CHECKER or not Path(CHECKER).is_file(),
    reason="the FMU Compliance Checker is not here (set FMUCHECK to fmuCheck.linux64)",
)
