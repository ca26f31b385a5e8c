"""Shared by every test directory: puts ``tests/`` on ``sys.path``.

pytest inserts the directory of each conftest.py into ``sys.path`` (rootdir-relative
"prepend" imports), so helper modules here, such as :mod:`shell_lines`, import the same
way from ``tests/test_docs.py`` and from ``tests/cli/``.
"""
