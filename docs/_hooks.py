"""mkdocs hook: one page per command, generated from the command tree at build time (never out of date).

``docs/commands/<name>.md`` for every top-level command of ``freqmap`` (a group such as ``bench`` gets its
subcommands on its page) and ``docs/commands/index.md`` linking them all, built from the click commands that
``freqmap --help`` prints (:func:`freqmap.cli.main.build_cli`). The nav names the index only; the command pages
are reached from it (``NOT_IN_NAV``), so a new command gets its page without an edit of mkdocs.yml.
"""

from __future__ import annotations

import inspect

from mkdocs.structure.files import File, InclusionLevel


def _options(cmd) -> str:
    rows = []
    for p in cmd.params:
        if getattr(p, "hidden", False):
            continue
        names = ", ".join(f"`{o}`" for o in (*p.opts, *p.secondary_opts)) if p.param_type_name == "option" \
            else f"`{p.name.upper()}`"
        default = "" if p.default in (None, False, ()) or p.param_type_name == "argument" else f"`{p.default}`"
        text = " ".join((getattr(p, "help", None) or "").split()).replace("|", "\\|")
        rows.append(f"| {names} | {text} | {default} |")
    if not rows:
        return ""
    return "| option | meaning | default |\n|---|---|---|\n" + "\n".join(rows) + "\n"


def _page(path: str, cmd) -> str:
    usage = " ".join(cmd.collect_usage_pieces(_ctx(cmd)))
    out = [f"# `{path}`\n", inspect.cleandoc(cmd.help or ""), "", f"```\n{path} {usage}\n```\n", _options(cmd)]
    for name, sub in getattr(cmd, "commands", {}).items():
        out += [f"## `{path} {name}`\n", inspect.cleandoc(sub.help or ""), "",
                f"```\n{path} {name} {' '.join(sub.collect_usage_pieces(_ctx(sub)))}\n```\n", _options(sub)]
    return "\n".join(out)


def _ctx(cmd):
    return cmd.context_class(cmd)  # typer carries its own click: take the command's own Context class


def on_files(files, config):
    from freqmap.cli.main import build_cli

    cli = build_cli()
    index = ["# Commands\n", "Every command prints tables by default and one JSON document with `--json`; bad input "
             "gives one `error:` line on stderr and exit code 2. The pages are generated from `freqmap --help` when "
             "the documentation is built.\n", "| command | what it does |", "|---|---|"]
    for name, cmd in cli.commands.items():
        files.append(File.generated(config, f"commands/{name}.md", content=_page(f"freqmap {name}", cmd),
                                    inclusion=InclusionLevel.NOT_IN_NAV))
        index.append(f"| [`freqmap {name}`]({name}.md) | {cmd.short_help or ''} |")
    files.append(File.generated(config, "commands/index.md", content="\n".join(index) + "\n"))
    return files
