"""Files the package installs to share/phri_gripper (config, models, firmware sources): found
in a colcon install through the ament index, else beside the packages in the source tree."""
from pathlib import Path

PACKAGE = 'phri_gripper'


def share_dir() -> Path:
    try:
        from ament_index_python.packages import get_package_share_directory
        installed = Path(get_package_share_directory(PACKAGE))
        if installed.is_dir():
            return installed
    except Exception:  # not installed in an ament prefix: use the source tree
        pass
    return Path(__file__).resolve().parent.parent


def share_path(*parts: str) -> Path:
    """A file or folder of the package's share directory (`parts` below it)."""
    return share_dir().joinpath(*parts)
