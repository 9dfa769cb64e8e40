"""The file BlueSky's plugin finder reads: written into a BlueSky ``plugins`` folder.

BlueSky 1.1.1 finds plugins by parsing the ``*.py`` files of its plugin folders for an
``init_plugin()`` that returns a literal configuration dict, and imports them as
``bluesky.plugins.<name>``. ptcot's plugin lives in an installed package, so the folder gets
this small file, which imports :mod:`ptcot_opt.peers.bluesky_plugin`. No BlueSky import here:
the file can be written before BlueSky starts.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["PLUGIN_FILE_TEXT", "write_plugin_file"]

PLUGIN_FILE_TEXT = '''"""PTCOT: ptcot_opt's certified conflict resolution for BlueSky
(written by ptcot_opt; the code is in ptcot_opt.peers.bluesky_plugin)."""
from ptcot_opt.peers.bluesky_plugin import init_plugin as _init_plugin


def init_plugin():
    config = {"plugin_name": "PTCOT", "plugin_type": "sim"}
    _init_plugin()
    return config
'''


def write_plugin_file(plugins_dir: str | Path) -> Path:
    """Write ``ptcot.py`` into a BlueSky ``plugins`` folder (e.g. ``~/bluesky/plugins``), the
    file BlueSky's plugin finder parses; it imports ptcot's plugin. Returns its path.

    The file is replaced atomically, so that concurrent runs sharing a folder never read half
    of it."""
    folder = Path(plugins_dir)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "ptcot.py"
    if path.is_file() and path.read_text(encoding="utf-8") == PLUGIN_FILE_TEXT:
        return path
    tmp = folder / f".ptcot.py.{os.getpid()}.tmp"
    tmp.write_text(PLUGIN_FILE_TEXT, encoding="utf-8")
    tmp.replace(path)
    return path
