"""Where this package's data files (urdf/, scenarios/, config/) are.

In the source tree (an editable install, or colcon --symlink-install) they sit
next to the Python package; in a plain colcon or pip install they are under the
package's ament share directory.
"""
from pathlib import Path

PACKAGE = 'nao_foql_sim'


def share_dir() -> Path:
    """Return the directory that holds package.xml, urdf/, scenarios/ and config/."""
    source = Path(__file__).resolve().parent.parent
    if (source / 'package.xml').is_file():
        return source
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory(PACKAGE))
