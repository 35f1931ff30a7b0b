# A throwaway workflow for test_slurm.py, run with --profile profiles/slurm on the test cluster:
# a chain of three rules, a job that Slurm kills at its time limit and that resumes from its
# checkpoint on the next attempt, and a job that fails. Each job records its Slurm job id.

# Seconds of work in `slow`: more than the first attempt gets (Slurm kills a job 60 to 90 s after
# it starts when runtime=1, as slurmctld checks time limits every 30 s), and little enough that
# the next attempt, resuming from the checkpoint, finishes within its own minute.
SLOW_SECONDS = 100


rule all:
    input:
        "chain/c.txt",
        "slow.txt",
        "fail.txt",


rule a:
    output:
        "chain/a.txt",
    shell:
        "echo a $SLURM_JOB_ID > {output}"


rule b:
    input:
        "chain/a.txt",
    output:
        "chain/b.txt",
    shell:
        "cat {input} > {output}; echo b $SLURM_JOB_ID >> {output}"


rule c:
    input:
        "chain/b.txt",
    output:
        "chain/c.txt",
    shell:
        "cat {input} > {output}; echo c $SLURM_JOB_ID >> {output}"


# slow.attempts gets one line per attempt: its Slurm job id and the progress it started from.
rule slow:
    output:
        "slow.txt",
    params:
        seconds=SLOW_SECONDS,
    resources:
        runtime=1,
    shell:
        """
        progress=$(cat slow.checkpoint 2>/dev/null || echo 0)
        echo "$SLURM_JOB_ID $progress" >> slow.attempts
        while [ "$progress" -lt {params.seconds} ]; do
            sleep 1
            progress=$((progress + 1))
            echo "$progress" > slow.checkpoint.tmp
            mv slow.checkpoint.tmp slow.checkpoint
        done
        cp slow.attempts {output}
        """


rule fail:
    output:
        "fail.txt",
    shell:
        "echo fail $SLURM_JOB_ID; echo 'failing on purpose' >&2; exit 3"
