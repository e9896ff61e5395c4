def pytest_addoption(parser):
    parser.addoption("--bench-large", action="store_true", default=False, help="add n = 1e8 to the size sweeps")
