"""Rule ranking: every candidate config of each env × agent in the selection rule's order, the
paper's selected configuration marked."""

import pandas as pd
from rule_setup import start

from qspirl.artefacts import provenance, read_json, write_atomic, write_parquet
from qspirl.evaluation.selection import ranking
from qspirl.report.tables import ranking_latex

log = start(snakemake)
params = snakemake.params
frames = [
    ranking(read_json(path), hparams, paper)
    for path, hparams, paper in zip(snakemake.input.selections, params.hparams, params.paper, strict=True)
]
table = pd.concat(frames, ignore_index=True)
write_parquet(snakemake.output.table, table, provenance({"pairs": params.pairs, "paper_choices": params.paper}))
write_atomic(snakemake.output.tex, lambda tmp: tmp.write_text(ranking_latex(table)))
for frame in frames:
    paper = frame[frame["paper_choice"]]
    where = f"paper's choice ranks {int(paper['rank'].iloc[0])}" if len(paper) else "paper's choice not searched"
    log.info("%s %s: %d configs, %s", frame["env"].iloc[0], frame["agent"].iloc[0], len(frame), where)
