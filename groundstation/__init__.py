import _ftsitl_cache

_ftsitl_cache.configure()  # numba cache keyed to the project's sources (see _ftsitl_cache)
