import os
import warnings

import pytest

warnings.filterwarnings("ignore", message=".*Box bound precision lowered.*")


def pytest_configure(config):
    """Under pytest-xdist (``make test``: a worker per core) each worker's torch gets its share of the
    cores, so that two workers' intra-op thread pools do not contend for the same ones."""
    workers = os.environ.get("PYTEST_XDIST_WORKER_COUNT")
    if workers:
        import torch

        torch.set_num_threads(max(1, len(os.sched_getaffinity(0)) // int(workers)))  # the cores this process may use


@pytest.fixture(autouse=True)
def _quiet_ale():
    from ale_py import ALEInterface, LoggerMode

    ALEInterface.setLoggerMode(LoggerMode.Error)
    yield


@pytest.fixture
def one_torch_thread():
    """Small nets on a shared 2-core machine run several times faster on one thread."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
