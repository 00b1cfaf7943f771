import warnings

import pytest

warnings.filterwarnings("ignore", message=".*Box bound precision lowered.*")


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
