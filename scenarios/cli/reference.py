"""docs/cli.md, made from the parser itself: `python -m scenarios.cli.reference > docs/cli.md`.

A test compares the file with what this prints, so the page cannot drift from `--help`.
"""

from __future__ import annotations

import argparse

from scenarios.cli.main import build_parser


def _subparsers(p: argparse.ArgumentParser) -> list[tuple[str, argparse.ArgumentParser, str]]:
    out = []
    for action in p._actions:  # argparse keeps its sub-commands here only
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help for a in action._choices_actions}
            out += [(name, sub, helps.get(name) or "") for name, sub in action.choices.items()]
    return out


def _options(p: argparse.ArgumentParser) -> list[str]:
    rows = []
    for a in p._actions:
        if isinstance(a, (argparse._HelpAction, argparse._SubParsersAction)):
            continue
        name = ", ".join(a.option_strings) or a.dest
        if a.option_strings and a.nargs != 0:
            name += f" {a.metavar or a.dest.upper()}"
        text = (a.help or "").replace("%(default)s", str(a.default)).replace("|", "\\|")
        quiet = a.default in (None, False, "", argparse.SUPPRESS) or a.required or "default" in text
        default = "" if quiet else f" (default: {a.default})"
        req = " **required**" if a.required and a.option_strings else ""
        rows.append(f"| `{name}` | {text}{req}{default} |")
    return rows


def _section(prefix: str, p: argparse.ArgumentParser, summary: str, out: list[str]) -> None:
    subs = _subparsers(p)
    if prefix:
        out += [f"## `{prefix}`", "", summary.rstrip(".") + "." if summary else "", ""]
        if p.description:
            out += [" ".join(p.description.split()), ""]
        opts = _options(p)
        if opts and not subs:
            out += ["| option | meaning |", "| --- | --- |", *opts, ""]
    for name, sub, help_ in subs:
        _section(f"{prefix} {name}".strip(), sub, help_, out)


def markdown() -> str:
    """The whole command reference."""
    parser = build_parser()
    out = ["# Command line", "",
           "Made from the parser by `python -m scenarios.cli.reference > docs/cli.md`; "
           "`gesturearm COMMAND --help` says the same.", "",
           " ".join((parser.description or "").split()), ""]
    _section("", parser, "", out)
    return "\n".join(line for line in out).rstrip() + "\n"


if __name__ == "__main__":
    print(markdown(), end="")
