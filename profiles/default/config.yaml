# Workflow profile: Snakemake applies it to every run of this Snakefile (pass --workflow-profile
# none to ignore it) and lets it override a --profile (profiles/slurm) key by key. So it sets only
# what every run wants; keep-going and retries stay at Snakemake's defaults here (false, 0: stop
# at the first failure, no retry, for a local run) and the slurm profile sets its own.
cores: 2
rerun-incomplete: true
printshellcmds: true
show-failed-logs: true
# While jobs wait, Snakemake plans a round at least once per timespan of this limit, and each
# round stat()s the inputs of every ready job; at its default, 100/1s, that is every second (the
# Snakefile keeps these timers to one at a time: docs/pipeline.md#scheduling). A finished job still
# starts the next ones at once, so a round every 3 s is the same rate at a third of the idle cost.
max-jobs-per-timespan: 300/3s
# Jobs are rerun when an input is newer (mtime), when the set of inputs changes (input), when a
# rule's params change (params), or its code or software stack (code, software-env): Snakemake's
# defaults, listed to make them visible. Every param is a value the job computes with (resolved
# environment and training constants, one candidate's key-sorted hyperparameters, seed lists), so
# changing one agent's candidates reruns only that agent's runs, its selection, table and
# evaluation, and the tables and figures that show it. Library code counts through params too:
# every rule's `code` param is the digest of the src/qspirl modules its script executes
# (qspirl.pipeline.provenance), so changing one reruns exactly the jobs that run it.
rerun-triggers: [mtime, params, input, software-env, code]
