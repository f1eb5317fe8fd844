"""Where robot files live: ``package://`` URIs resolved against package folders and example-robot-data's
installed share folder (found from the installation, never a hard-coded path)."""

from __future__ import annotations

from pathlib import Path

from .errors import RobotError


def share_dirs() -> list[Path]:
    """example-robot-data's share folder(s), ``<site-packages>/cmeel.prefix/share``, found from sysconfig."""
    import site
    import sysconfig

    roots = [sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"], *site.getsitepackages()]
    out: list[Path] = []
    for root in roots:
        share = Path(root) / "cmeel.prefix" / "share"
        if share.is_dir() and share not in out:
            out.append(share)
    return out


def resolve_uri(uri: str, package_dirs=(), base_dir=None) -> Path:
    """A mesh or URDF reference → a file: ``package://NAME/rest`` is looked up as ``DIR/NAME/rest`` (or
    ``DIR/rest`` when DIR itself is named NAME) over ``package_dirs`` then the share folders; ``file://`` and
    relative paths are taken relative to ``base_dir``. Raises RobotError saying where it looked."""
    uri = str(uri)
    if uri.startswith("package://"):
        rest = uri[len("package://") :]
        name, _, tail = rest.partition("/")
        dirs = [*map(Path, package_dirs), *share_dirs()]
        for base in dirs:
            for path in (base / rest, base / tail if base.name == name else None):
                if path is not None and path.exists():
                    return path
        raise RobotError(
            f"cannot resolve {uri}: not under {', '.join(map(str, dirs)) or 'any package folder'}"
        )
    if uri.startswith("file://"):
        uri = uri[len("file://") :]
    path = Path(uri)
    return path if path.is_absolute() or base_dir is None else Path(base_dir) / path


def package_uri(path, package_dirs=()) -> str | None:
    """``path`` as ``package://NAME/rest`` when it lies in a package folder (a reference that works on
    another machine), else None."""
    path = Path(path).resolve()
    for base in [*map(Path, package_dirs), *share_dirs()]:
        try:
            rel = path.relative_to(base.resolve())
        except ValueError:
            continue
        if len(rel.parts) > 1:
            return "package://" + rel.as_posix()
    return None
