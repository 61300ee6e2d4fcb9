# A package, so that these test modules (test_callbacks.py, test_save_load.py, ...) do not clash with the
# modules of the same name in tests/, and can import the shared stand-ins from .algos.
