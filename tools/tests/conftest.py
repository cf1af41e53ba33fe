"""Shared pytest setup: repo on sys.path, one CPU thread, a clear skip without torch.

Without torch every test module that needs it (directly or through the
module it tests) is reported as skipped with `TORCH_MISSING`; the modules
that need only numpy and OpenCV still run.
"""

import pathlib
import sys

import pytest

#: Repository root (the folder holding ``tools/``).
REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

#: Skip reason of the tests that need torch when it cannot be imported.
TORCH_MISSING = ("torch is not importable: install tools/requirements.txt "
                 "(python3 -m venv tools/.venv && tools/.venv/bin/pip install -r tools/requirements.txt)")

try:
    import torch
except ImportError:
    torch = None
else:
    torch.set_num_threads(1)


def _needs_missing_torch(err: BaseException) -> bool:
    """Whether `err` (or an exception it chains from) is torch failing to import."""
    while err is not None:
        if isinstance(err, ImportError) and (err.name or "").split(".")[0] == "torch":
            return True
        err = err.__cause__ or err.__context__
    return False


class TorchOptionalModule(pytest.Module):
    """A test module that is skipped, not an error, when it needs the missing torch."""

    def _getobj(self):
        try:
            return super()._getobj()
        except self.CollectError as err:
            if torch is None and _needs_missing_torch(err):
                raise pytest.skip.Exception(TORCH_MISSING, allow_module_level=True) from err
            raise


def pytest_pycollect_makemodule(module_path, parent):
    """Collect test modules as `TorchOptionalModule` when torch is missing."""
    if torch is None:
        return TorchOptionalModule.from_parent(parent, path=module_path)
    return None


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item):
    """Turn a test's own late import of torch into a skip when torch is missing."""
    outcome = yield
    err = outcome.excinfo[1] if outcome.excinfo else None
    if torch is None and err is not None and _needs_missing_torch(err):
        outcome.force_exception(pytest.skip.Exception(TORCH_MISSING))
