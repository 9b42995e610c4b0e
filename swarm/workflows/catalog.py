"""`swarm list` and `swarm validate`: the shipped scenario files, and what a scenario holds
once it has been checked (without running it)."""

from __future__ import annotations

import tomllib

from ..outputs.tables import plural, text_table


def shipped_scenarios() -> list[tuple[str, str]]:
    """(NAME, first line of its description) of every shipped scenario: `swarm run NAME` (or
    validate, design, ...) finds it from any directory."""
    from ..scenario import shipped_dir

    rows = []
    for f in sorted(shipped_dir().glob("*.toml")):
        try:
            meta = tomllib.loads(f.read_text()).get("scenario", {})
        except tomllib.TOMLDecodeError:
            meta = {"description": "(not valid TOML)"}
        rows.append((f.stem, meta.get("description", "").split("\n")[0]))
    return rows


def shipped_text() -> str:
    rows = [list(r) for r in shipped_scenarios()]
    return "\n".join(text_table(["scenario", "description"], rows)[1:])  # no header line, as before


def shipped_hint() -> str:
    """Where the shipped scenarios are and how to run one (for stderr, beside the list)."""
    from ..scenario import shipped_dir

    return f"run one by name from any directory: swarm run NAME (files in {shipped_dir()})"


def validation_text(sc, path) -> str:
    """One line: the scenario checked, its swimmers and groups, field, run mode and sections."""
    n = 0 if sc.population is None else sc.population.size
    groups = ", ".join(f"{g.name} ({g.count})" for g in sc.groups) or "none"
    fld = "none" if sc.field is None else f"{sc.field.kind}, {sc.units.period_text(sc.field.period)}"
    extra = (", sections: " + ", ".join(sc.sections)) if sc.sections else ""
    return f"{path}: ok: scenario {sc.name!r}, {plural(n, 'swimmer')} in groups {groups}; field {fld}; mode {sc.run.mode}{extra}"
