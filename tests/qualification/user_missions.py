"""A user's own mission file for the command tests: a shipped mission copied into a folder of the test's,
under another name and with some of its text changed."""

from pathlib import Path

from vehicles import missions


def user_mission(folder, vehicle: str, shipped: str, name: str, **changes: str) -> Path:
    """``folder/<name>.toml``: ``vehicle``'s shipped mission ``shipped`` named ``name``, each ``old`` text replaced
    by its ``new`` one (``changes`` as ``{old: new}``; every ``old`` must occur)."""
    text = (missions.PACKAGE_ROOT / vehicle / "missions" / f"{shipped}.toml").read_text()
    text = text.replace(f'name = "{shipped}"', f'name = "{name}"')
    for old, new in changes.items():
        assert old in text, f"{old!r} is not in {vehicle}/{shipped}.toml"
        text = text.replace(old, new)
    path = Path(folder) / f"{name}.toml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path
