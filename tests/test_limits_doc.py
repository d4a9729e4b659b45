"""docs/limits.md is generated from the bounds in the code: fail when it is stale."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_limits_page_is_current():
    proc = subprocess.run([sys.executable, str(ROOT / "tools/make_limits.py"), "--check"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
