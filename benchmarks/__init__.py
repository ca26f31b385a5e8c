"""Benchmarks and studies of cmommt: scripts over its public API, never imported by it.

Run each from the repository root as a module, ``python -m benchmarks.NAME [--help]``,
so that one script can import another's helpers as ``benchmarks.NAME`` (no
``sys.path`` edits); ``tests/test_benchmark_scripts.py`` runs every script's ``--help``
and a tiny real run of the quick ones.
"""
