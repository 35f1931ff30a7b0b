"""Rule report_pdf: the reproduction report compiled with the TeX engine found when the DAG was built."""

from rule_setup import start

from qspirl.report.latex_document import compile_report

log = start(snakemake)
output = compile_report(snakemake.input.tex, snakemake.output.pdf, snakemake.params.engine)
log.info("%s output:\n%s", snakemake.params.engine, output)
