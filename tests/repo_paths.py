"""Where things are, for the tests in every folder under ``tests/`` (one place, so that moving
a test file changes none of its paths).

``ROOT`` the checkout; ``TEST_DATA`` ``tests/data`` (hand-written and reference files);
``MISSIONS`` and ``SCRIPTS`` the checkout's folders; ``SHARED_LOGS`` the real PX4 logs that may
lie beside the checkout (``../shared/data/logs``): the tests that read them skip, saying why,
where they are absent.
"""

from __future__ import annotations

from pathlib import Path

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent
TEST_DATA = TESTS / "data"
MISSIONS = ROOT / "missions"
SCRIPTS = ROOT / "scripts"
SHARED_LOGS = ROOT.parent / "shared" / "data" / "logs"
