"""Rule report_source: the report's LaTeX beside what it reads, its section switches, and its status."""

import shutil

from rule_setup import start

from qspirl.artefacts import write_atomic, write_json
from qspirl.report.latex_document import report_status, sections_latex

log = start(snakemake)
out, sections = snakemake.output, list(snakemake.params.sections)
write_atomic(out.tex, lambda tmp: shutil.copyfile(snakemake.input.source, tmp))
text = sections_latex(sections, snakemake.params.envs)
write_atomic(out.sections, lambda tmp: tmp.write_text(text))
write_json(out.status, report_status(snakemake.params.engine, out.tex, snakemake.params.pdf, sections))
log.info("sections %s; engine %s", sections, snakemake.params.engine)
