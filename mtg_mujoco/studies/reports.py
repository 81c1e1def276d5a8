"""The experiments' reports: from the finished runs to tables, figures, what was measured and
compared, and the markdown pages (and their copies beside the repository's docs)."""

from __future__ import annotations

import time
from pathlib import Path

from . import experiments as ex


def paper_report(plan, done, out: Path, args, sw, cmd: str, start: float, reused: int,
                 progress=None) -> list:
    """`experiments paper`: tables, figures, the sensitivity study and results.md (and the docs
    copy); returns the paper's claims with what was measured of each. `args`: the command's
    options (format, jobs, scheduler, docs)."""
    rows = ex.aggregate(ex.collect(done))
    table_md = ex.write_table(out, rows, list(plan.base))
    fig_names = ex.experiment_figures(out, plan, done, args.format)
    measured = ex.claims(rows, ex.oracles(done))
    sens = ""
    if sw is not None:
        from .sweep import run_sweep, write_outputs

        srows, traces, failures = run_sweep(sw, args.jobs, progress, scheduler=args.scheduler,
                                            store=out / "sensitivity" / "runs")
        if progress is not None and hasattr(progress, "end"):
            progress.end()
        write_outputs(out / "sensitivity", sw, srows, traces, failures, 0.0, args.format)
        sens = ex.sensitivity_text(srows, sw, shown(sw.source))
    wall = time.perf_counter() - start  # runs, sensitivity study and figures
    (out / "results.md").write_text(contents(ex.results_md(
        cmd, plan, done, table_md, measured, fig_names, "", sens, wall, reused)))
    if args.docs is not None:  # the same figures beside the repository's RESULTS.md
        img = args.docs / "results"
        img.mkdir(parents=True, exist_ok=True)
        from ..outputs.style import resolution

        with resolution(100):  # lighter copies for the repository
            ex.experiment_figures(img, plan, done, args.format)
        (args.docs / "RESULTS.md").write_text(contents(ex.results_md(
            cmd, plan, done, table_md, measured, fig_names, "results/", sens, wall, reused)))
    return measured


def methods_report(plan, done, out: Path, args, cmd: str, start: float, reused: int
                   ) -> list[str]:
    """`experiments methods`: ranking.csv / .md, Pareto and NRMSE(t) figures, METHODS.md (and the
    docs copy); returns its comparisons, a line each. `args`: the command's options (format,
    report, docs)."""
    from . import benchmark as bm
    from .bodies import body_variants

    # the methods are ranked on the point mass; the bodies have a section of their own
    everything, bodies = done, body_variants(plan)
    done = {r: v for r, v in done.items() if r.variant not in bodies}
    values = bm.collect(done)
    rows = bm.aggregate(values)
    order = bm.group_order(plan)
    table = bm.write_ranking(out, rows, order)
    names = bm.figures(out, plan, done, rows, values, args.format)
    wall = time.perf_counter() - start
    title = {} if args.report == "METHODS" else {
        "title": f"{args.report}: every method and variant across seeds"}
    (out / f"{args.report}.md").write_text(contents(bm.methods_md(
        cmd, plan, rows, values, table, names, "", wall, reused, done, everything=everything,
        **title)))
    if args.docs is not None:
        from ..outputs.style import resolution

        folder = args.report.lower()
        img = args.docs / folder
        img.mkdir(parents=True, exist_ok=True)
        with resolution(100):  # lighter copies for the repository
            bm.figures(img, plan, done, rows, values, args.format)
        page = args.docs / f"{args.report}.md"
        text = bm.methods_md(cmd, plan, rows, values, table, names, f"{folder}/", wall, reused,
                             done, everything=everything, **title)
        methods = args.docs / "METHODS.md"
        unseen = bm.unseen_md(plan, values)
        unseen += bm.unseen_why(plan, done) if unseen else []
        if unseen and unseen[1] == bm.UNSEEN_HEADING and page != methods and methods.exists():
            # the test family's comparisons also stand in METHODS.md, with this page's name
            cite = [f"From `{cmd}` ({args.report}.md has its ranking and figures)."]
            curves = [""] + [f"![{n}]({folder}/{n})" for n in names if n.startswith("pareto")]
            methods.write_text(contents(bm.splice(methods.read_text(), bm.UNSEEN_HEADING,
                                                  unseen[:3] + cite + unseen[2:] + curves
                                                  + [""])))
        elif page == methods and not unseen and methods.exists():  # keep the unseen section
            kept = bm.section(methods.read_text(), bm.UNSEEN_HEADING)
            if kept:
                text = bm.splice(text, bm.UNSEEN_HEADING, kept)
        page.write_text(contents(text))
    return [s.replace("**", "") for s in bm.findings(rows, order)] + \
        [s for b in plan.backends for s in bm.gaps_against_uniform(values, b)]


TOC = ("<!-- contents -->", "<!-- /contents -->")


def anchor(heading: str) -> str:
    """The link GitHub's markdown gives a heading: lower case, spaces to '-', punctuation
    other than '-' and '_' dropped."""
    kept = "".join(c for c in heading.strip().lower() if c.isalnum() or c in " -_")
    return "#" + kept.replace(" ", "-")


def contents(text: str) -> str:
    """A report page with a table of contents of its sections (its `## ` headings) before the
    first of them; an earlier one is replaced (a page spliced and written again)."""
    if TOC[0] in text:
        a, b = text.index(TOC[0]), text.index(TOC[1]) + len(TOC[1])
        text = text[:a].rstrip("\n") + "\n\n" + text[b:].lstrip("\n")
    lines = text.split("\n")
    heads = [ln[3:] for ln in lines if ln.startswith("## ")]
    if len(heads) < 2:
        return text
    first = lines.index("## " + heads[0])
    toc = [TOC[0], *(f"- [{h}]({anchor(h)})" for h in heads), TOC[1], ""]
    return "\n".join(lines[:first] + toc + lines[first:])


def shown(path: str | Path) -> str:
    """A packaged file as scenarios/NAME, anything else as given."""
    from ..loading import PACKAGED

    p = Path(path).resolve()
    return f"scenarios/{p.name}" if p.parent == PACKAGED.resolve() else str(path)
