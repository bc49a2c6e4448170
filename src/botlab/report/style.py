"""The page's inline stylesheet: system fonts only (nothing fetched), print-friendly."""

CSS = """
:root { color-scheme: light; --ink: #1d2329; --muted: #5b6670; --rule: #d5dbe0;
        --panel: #f5f7f9; --accent: #1f5f8b; --warn: #8a5a00; --warn-bg: #fff6e0;
        --bad: #9b1c1c; --bad-bg: #fdecec; }
* { box-sizing: border-box; }
html { font-size: 16px; }
body { margin: 0 auto; max-width: 64rem; padding: 1.5rem 1.25rem 3rem; color: var(--ink);
       background: #fff; line-height: 1.5;
       font-family: system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif; }
h1 { font-size: 1.7rem; margin: 0 0 .4rem; }
h2 { font-size: 1.3rem; margin: 2.2rem 0 .6rem; padding-bottom: .2rem; border-bottom: 1px solid var(--rule); }
a { color: var(--accent); }
code, pre { font-family: ui-monospace, "DejaVu Sans Mono", Menlo, Consolas, monospace; font-size: .88rem; }
header { border-bottom: 2px solid var(--ink); padding-bottom: .8rem; }
dl.meta { display: grid; grid-template-columns: max-content 1fr; gap: .1rem 1rem; margin: .4rem 0 0; }
dl.meta dt { color: var(--muted); }
dl.meta dd { margin: 0; overflow-wrap: anywhere; }
nav ol { padding-left: 1.6rem; margin: .3rem 0; }
nav .status, nav .duration { color: var(--muted); font-size: .9rem; }
.notice { padding: .6rem .8rem; border-left: 4px solid var(--warn); background: var(--warn-bg); }
.notice.failed { border-left-color: var(--bad); background: var(--bad-bg); }
figure { margin: 1.2rem 0; break-inside: avoid; page-break-inside: avoid; }
figure img { display: block; max-width: 100%; height: auto; margin: 0 auto; }
figcaption, caption, p.caption { font-size: .92rem; color: var(--muted); text-align: left; }
figcaption { margin-top: .3rem; }
caption { caption-side: top; padding-bottom: .3rem; }
.label { font-weight: 600; color: var(--ink); }
/* A table is a figure: its caption above, then a box that scrolls sideways on its own when the
   table is wider than the column (so the page never does), then its notes. */
div.table { margin: 1.2rem 0; break-inside: avoid; page-break-inside: avoid; }
div.table > p.caption { margin: 0 0 .3rem; }
/* A box that scrolls must not hand its content's width to its ancestors: without size
   containment its min-content width is the table's (CSS Sizing), and any ancestor that sizes
   to its content (a grid or flex item's min-width: auto, a float, an inline-block, a page that
   embeds this one) grows to the widest table, and the page scrolls sideways.  contain:
   inline-size makes the box's own width the column's whatever it holds; min-width: 0 and
   max-width: 100% say the same for a browser without containment. */
.table-scroll, details pre { overflow-x: auto; min-width: 0; max-width: 100%; contain: inline-size; }
.table-scroll:focus-visible { outline: 2px solid var(--accent); outline-offset: 2px; }
table { border-collapse: collapse; font-size: .9rem; break-inside: avoid; }
th, td { padding: .25rem .5rem; border-bottom: 1px solid var(--rule); vertical-align: top; }
thead th { border-bottom: 2px solid var(--ink); text-align: left; }
th.num, td.num { text-align: right; font-variant-numeric: tabular-nums; }
/* a number is one word: never broken at its minus sign or exponent */
td.num, td.word { white-space: nowrap; }
p.table-notes { font-size: .88rem; color: var(--muted); margin-top: .2rem; }
details { margin: .8rem 0; padding: .4rem .8rem; background: var(--panel); border-radius: 4px; }
details summary { cursor: pointer; }
details pre { white-space: pre; margin: .6rem 0 .2rem; }
table.metrics td:first-child { font-family: ui-monospace, "DejaVu Sans Mono", monospace; font-size: .85rem;
                               overflow-wrap: anywhere; }
footer { margin-top: 3rem; padding-top: .8rem; border-top: 1px solid var(--rule); color: var(--muted);
         font-size: .9rem; }
@media print {
  body { max-width: none; padding: 0; font-size: 11pt; }
  .table-scroll { overflow: visible; contain: none; }
  details { display: none; }
  h2 { break-after: avoid; page-break-after: avoid; }
  a { color: inherit; text-decoration: none; }
}
""".strip()
