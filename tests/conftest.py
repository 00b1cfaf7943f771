import warnings

import pytest

warnings.filterwarnings("ignore", message=".*Box bound precision lowered.*")


@pytest.fixture(autouse=True)
def _quiet_ale():
    from ale_py import ALEInterface, LoggerMode

    ALEInterface.setLoggerMode(LoggerMode.Error)
    yield
