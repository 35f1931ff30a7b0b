"""Our results side by side with the paper's: per-number agreement, its qualitative claims, LaTeX.

Agreement rule: for each env x agent x metric, z = (ours - paper) / sqrt(se_ours² + se_paper²),
with both SEs over test episodes; the row "agrees" when |z| < 2 and "differs" otherwise, roughly a
two-sided 5% test under a normal approximation of two independent estimates. It is one test per
row, not corrected for the 60 rows: even a perfect reproduction shows about three "differs" by
chance. A row whose z is undefined (no SE, e.g. PL of an agent without successes) is "undetermined".

The claims (``paper_claims``) are the paper's sentences of §IV-B made precise:

- (a) per env, QSNN has the best overall trade-off: its mean rank over SR and SPL (higher better)
  and PL and TR (lower better) is the lowest or tied-lowest; ties share the average rank, a
  missing value ranks last.
- (b) spiking agents (SNN, QSNN) are more robust than dense ones (MLP, QMLP) as the grid grows:
  from the smallest to the largest env, the mean SR of the spiking pair changes no worse than that
  of the dense pair, and in the largest env the spiking pair's mean SR is at least the dense one's.
- (c) per env, QSNN matches or improves on SNN: for SR and for SPL, QSNN - SNN >= -sqrt(se_q² +
  se_s²) (a missing SE counts as zero).
- (d) per env, the Q-table is competitive in SR (at most 0.05 below the best SR) but yields longer
  (PL above the median PL of the other agents) and more oscillatory (TR above every other agent's)
  paths.

``holds`` is True or False, or NA where the table lacks the agents or sizes a claim needs. With
several training seeds the claims are judged on the means over seeds of the selected configurations
(``basis``; their SE is the SE over seeds, so claim (c)'s tolerance is training noise), since a
single run is one draw of it; with one seed, on the reported run and its SEs over test episodes.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
import pandas as pd

from ..constants import AGENT_LABELS, PROTOCOLS
from ..errors import ArtefactError
from .latex import latex_escape
from .paper_results import is_reference, load_paper_results
from .tables import METRICS, env_label, format_mean_se

#: The paper's greedy policy, π(s) = argmax over all five actions (§III-D): the protocol every
#: comparison with the paper reads.
PAPERS_PROTOCOL: str = PROTOCOLS[0]
#: Metrics compared with the paper, in order.
COMPARED_METRICS: tuple[str, ...] = ("sr", "spl", "pl", "tr")
#: |z| below this agrees with the paper.
Z_AGREES: float = 2.0
#: How far below the best SR the Q-table's SR may be and still count as competitive (claim d).
SR_TOLERANCE: float = 0.05
#: Columns of :func:`versus_paper`, in order.
VERSUS_COLUMNS: tuple[str, ...] = (
    "env",
    "agent",
    "metric",
    "ours",
    "ours_se",
    "paper",
    "paper_se",
    "difference",
    "combined_se",
    "z",
    "verdict",
)
#: Columns of :func:`paper_claims`, in order.
CLAIM_COLUMNS: tuple[str, ...] = ("claim", "statement", "env", "holds", "detail", "basis")
#: The ``basis`` of a claims table judged on the reported run.
REPORTED_RUN: str = "the reported run"
#: The claims, as checked.
STATEMENTS: dict[str, str] = {
    "a": "QSNN has the best overall trade-off (best mean rank over SR, SPL, PL and TR)",
    "b": "Spiking agents (SNN, QSNN) are more robust than dense ones (MLP, QMLP) as the grid grows",
    "c": "QSNN matches or improves on SNN (SR and SPL no worse than one combined SE below)",
    "d": "Q-table: competitive SR but longer and more oscillatory paths",
}
SPIKING: tuple[str, str] = ("snn", "qsnn")
DENSE: tuple[str, str] = ("mlp", "qmlp")
METRIC_LABELS: dict[str, str] = {"sr": "SR", "spl": "SPL", "pl": "PL (m)", "tr": "TR"}
_HIGHER_BETTER: dict[str, bool] = {metric: METRICS[metric][3] for metric in COMPARED_METRICS}
_EPS: float = 1e-9


# ----------------------------------------------------------------------------------------------
# Number by number
# ----------------------------------------------------------------------------------------------


def _require(table: pd.DataFrame, columns: Iterable[str], what: str) -> None:
    """ArtefactError naming the columns a table lacks."""
    missing = [column for column in columns if column not in table.columns]
    if missing:
        raise ArtefactError(f"{what} lacks column(s) {missing}; pass a table with the main_results.parquet schema")


def _z(difference: float, combined_se: float) -> float:
    """difference / combined SE; 0 for no difference at zero SE, ±inf for one, NaN when undefined."""
    if math.isnan(difference) or math.isnan(combined_se):
        return math.nan
    if combined_se == 0:
        return 0.0 if difference == 0 else math.copysign(math.inf, difference)
    return difference / combined_se


def _verdict(z: float) -> str:
    """'agrees' for |z| < 2, 'differs' otherwise, 'undetermined' without a z."""
    if math.isnan(z):
        return "undetermined"
    return "agrees" if abs(z) < Z_AGREES else "differs"


def under_papers_protocol(ours: pd.DataFrame) -> pd.DataFrame:
    """A main table's metric columns under the paper's greedy protocol (the argmax over all five actions,
    §III-D): its ``{metric}_unmasked`` columns where it has them, whatever its headline protocol."""
    columns = {f"{m}_{PAPERS_PROTOCOL}{suffix}": f"{m}{suffix}" for m in COMPARED_METRICS for suffix in ("", "_se")}
    if not set(columns) <= set(ours.columns):
        return ours
    return ours.drop(columns=list(columns.values())).rename(columns=columns)


def versus_paper(ours: pd.DataFrame, paper: pd.DataFrame | None = None) -> pd.DataFrame:
    """Per env x agent x metric: ours, the paper's, their difference, z and verdict (module doc).

    Only env x agent pairs present in both tables appear (a smoke run's sizes are not the paper's),
    by env ascending and in our table's agent order.
    """
    if is_reference(ours):
        raise ArtefactError("versus_paper got the paper's reference table as ours; pass our main_results table")
    paper = load_paper_results() if paper is None else paper
    ours = under_papers_protocol(ours)
    needed = ["env", "agent", *(f"{m}{suffix}" for m in COMPARED_METRICS for suffix in ("", "_se"))]
    _require(ours, needed, "our results table")
    _require(paper, needed, "the paper's table")
    joined = ours[needed].merge(paper[needed], on=["env", "agent"], suffixes=("_ours", "_paper"))
    rows = []
    for _, row in joined.iterrows():
        for metric in COMPARED_METRICS:
            mine, theirs = float(row[f"{metric}_ours"]), float(row[f"{metric}_paper"])
            se_mine, se_theirs = float(row[f"{metric}_se_ours"]), float(row[f"{metric}_se_paper"])
            combined = math.sqrt(se_mine**2 + se_theirs**2)
            z = _z(mine - theirs, combined)
            rows.append(
                {
                    "env": int(row["env"]),
                    "agent": row["agent"],
                    "metric": metric,
                    "ours": mine,
                    "ours_se": se_mine,
                    "paper": theirs,
                    "paper_se": se_theirs,
                    "difference": mine - theirs,
                    "combined_se": combined,
                    "z": z,
                    "verdict": _verdict(z),
                }
            )
    rows.sort(key=lambda r: r["env"])
    return pd.DataFrame(rows, columns=list(VERSUS_COLUMNS))


# ----------------------------------------------------------------------------------------------
# The paper's claims
# ----------------------------------------------------------------------------------------------


def _label(agent: str) -> str:
    """The paper's name of an agent."""
    return AGENT_LABELS.get(agent, agent)


def _size(env: int) -> str:
    """'20x20' in plain text."""
    return f"{int(env)}x{int(env)}"


def _claim(claim: str, env: int | None, holds: bool | None, detail: str) -> dict[str, object]:
    """One row of the claims table."""
    return {
        "claim": claim,
        "statement": STATEMENTS[claim],
        "env": pd.NA if env is None else int(env),
        "holds": pd.NA if holds is None else bool(holds),
        "detail": detail,
    }


def _blocks(ours: pd.DataFrame) -> dict[int, pd.DataFrame]:
    """Env -> that env's rows indexed by agent."""
    return {int(env): block.set_index("agent") for env, block in ours.groupby("env")}


def _trade_off(env: int, block: pd.DataFrame) -> dict[str, object]:
    """Claim (a) in one env."""
    if "qsnn" not in block.index or len(block) < 2:
        return _claim("a", env, None, f"{_size(env)} lacks QSNN or any agent to rank it against")
    ranks = pd.DataFrame(
        {
            m: block[m].astype(float).rank(ascending=not _HIGHER_BETTER[m], method="average", na_option="bottom")
            for m in COMPARED_METRICS
        }
    )
    mean_rank = ranks.mean(axis=1).sort_values(kind="stable")
    qsnn = mean_rank["qsnn"]
    holds = qsnn <= mean_rank.min() + _EPS
    per_metric = ", ".join(f"{METRIC_LABELS[m].split()[0]} {ranks.at['qsnn', m]:g}" for m in COMPARED_METRICS)
    others = mean_rank.drop("qsnn")
    rival, rival_rank = others.index[0], others.iloc[0]
    relation = "ahead of" if qsnn < rival_rank - _EPS else ("tied with" if holds else "behind")
    return _claim(
        "a",
        env,
        holds,
        f"In {_size(env)}, QSNN's mean rank is {qsnn:.2f} among {len(block)} agents ({per_metric}); "
        f"it is {relation} {_label(rival)}, the best other agent, at {rival_rank:.2f}.",
    )


def _pair_sr(block: pd.DataFrame, agents: tuple[str, str]) -> float:
    """Mean SR of two agents in one env."""
    return float(block.loc[list(agents), "sr"].astype(float).mean())


def _robustness(blocks: dict[int, pd.DataFrame]) -> dict[str, object]:
    """Claim (b) over all envs that hold the four network agents."""
    envs = sorted(env for env, block in blocks.items() if set(SPIKING + DENSE) <= set(block.index))
    if len(envs) < 2:
        return _claim("b", None, None, "needs SNN, QSNN, MLP and QMLP in at least two environment sizes")
    small, large = blocks[envs[0]], blocks[envs[-1]]
    spiking = (_pair_sr(small, SPIKING), _pair_sr(large, SPIKING))
    dense = (_pair_sr(small, DENSE), _pair_sr(large, DENSE))
    change_spiking, change_dense = spiking[1] - spiking[0], dense[1] - dense[0]
    holds = change_spiking >= change_dense - _EPS and spiking[1] >= dense[1] - _EPS
    return _claim(
        "b",
        None,
        holds,
        f"From {_size(envs[0])} to {_size(envs[-1])} the mean SR of SNN and QSNN goes {spiking[0]:.3f} to "
        f"{spiking[1]:.3f} ({change_spiking:+.3f}), that of MLP and QMLP {dense[0]:.3f} to {dense[1]:.3f} "
        f"({change_dense:+.3f}); in {_size(envs[-1])} spiking {spiking[1]:.3f} against dense {dense[1]:.3f}.",
    )


def _se(value: object) -> float:
    """An SE as a float, a missing one as zero."""
    number = float(value)
    return 0.0 if math.isnan(number) else number


def _quantum_spiking(env: int, block: pd.DataFrame) -> dict[str, object]:
    """Claim (c) in one env."""
    if not {"qsnn", "snn"} <= set(block.index):
        return _claim("c", env, None, f"{_size(env)} lacks QSNN or SNN")
    parts, holds = [], True
    for metric in ("sr", "spl"):
        q, s = float(block.at["qsnn", metric]), float(block.at["snn", metric])
        tolerance = math.hypot(_se(block.at["qsnn", f"{metric}_se"]), _se(block.at["snn", f"{metric}_se"]))
        ok = q - s >= -tolerance - _EPS
        holds = holds and ok
        where = "at or above SNN" if q >= s else ("within" if ok else "more than")
        suffix = "" if q >= s else f" one combined SE ({tolerance:.4f}) below SNN"
        parts.append(f"{METRIC_LABELS[metric]} {q:.4f} vs {s:.4f} ({q - s:+.4f}, {where}{suffix})")
    return _claim("c", env, holds, f"In {_size(env)}, QSNN against SNN: " + "; ".join(parts) + ".")


def _number(value: float, spec: str) -> str:
    """``value`` formatted, or a plain-words note where it is undefined (a PL without any success)."""
    return "undefined (no successful episode)" if math.isnan(value) else format(value, spec)


def _qtable(env: int, block: pd.DataFrame) -> dict[str, object]:
    """Claim (d) in one env."""
    if "qtable" not in block.index or len(block) < 2:
        return _claim("d", env, None, f"{_size(env)} lacks the Q-table or any agent to compare it with")
    sr, pl, tr = (float(block.at["qtable", m]) for m in ("sr", "pl", "tr"))
    others = block.drop("qtable")
    best_sr = float(block["sr"].astype(float).max())
    median_pl = float(np.nanmedian(others["pl"].astype(float))) if others["pl"].notna().any() else math.nan
    max_tr = float(others["tr"].astype(float).max())
    checks = (best_sr - sr <= SR_TOLERANCE + _EPS, pl > median_pl, tr > max_tr)
    competitive, longer, oscillatory = ("yes" if ok else "no" for ok in checks)
    return _claim(
        "d",
        env,
        all(checks),
        f"In {_size(env)}: SR {sr:.3f} against the best {best_sr:.3f}, within {SR_TOLERANCE:g}: {competitive}; "
        f"PL {_number(pl, '.2f')} above the others' median {_number(median_pl, '.2f')}: {longer}; "
        f"TR {tr:.4f} above the others' highest {max_tr:.4f}: {oscillatory}.",
    )


def seed_means(seeds: pd.DataFrame) -> pd.DataFrame:
    """A seed summary's rows (``qspirl.evaluation.stats.seed_summary``, one protocol) in the main table's
    metric columns: each metric its mean over seeds, its SE the SE over seeds."""
    _require(seeds, ["env", "agent", *(f"{m}_{part}" for m in COMPARED_METRICS for part in ("mean", "se"))],
             "the seed summary")  # fmt: skip
    columns = {"env": "env", "agent": "agent"} | {f"{m}_mean": m for m in COMPARED_METRICS}
    columns |= {f"{m}_se": f"{m}_se" for m in COMPARED_METRICS}
    return seeds[list(columns)].rename(columns=columns)


def claims_basis(ours: pd.DataFrame, seeds: pd.DataFrame | None) -> tuple[pd.DataFrame, str]:
    """What the claims are judged on: the seed means where ``seeds`` (the seed summary's rows under the
    paper's protocol) averages several seeds, else the main table under the paper's protocol."""
    if seeds is not None and len(seeds) and int(seeds["n_seeds"].max()) >= 2:
        return seed_means(seeds), f"the means over {int(seeds['n_seeds'].max())} training seeds"
    return under_papers_protocol(ours), REPORTED_RUN


def paper_claims(ours: pd.DataFrame, seeds: pd.DataFrame | None = None) -> pd.DataFrame:
    """The paper's qualitative claims (a)-(d) checked one by one under the paper's greedy protocol, on
    :func:`claims_basis`: the seed means with several training seeds, else the main-results table."""
    ours, basis = claims_basis(ours, seeds)
    _require(ours, ["env", "agent", *COMPARED_METRICS, "sr_se", "spl_se"], "the results table")
    blocks = _blocks(ours)
    rows = [_trade_off(env, block) for env, block in blocks.items()]
    rows.append(_robustness(blocks))
    rows += [_quantum_spiking(env, block) for env, block in blocks.items()]
    rows += [_qtable(env, block) for env, block in blocks.items()]
    table = pd.DataFrame([row | {"basis": basis} for row in rows], columns=list(CLAIM_COLUMNS))
    return table.astype({"env": "Int64", "holds": "boolean"})


# ----------------------------------------------------------------------------------------------
# LaTeX
# ----------------------------------------------------------------------------------------------


def format_signed(value: float, decimals: int) -> str:
    """'$+0.010$' / '$-0.010$', or '--'."""
    if math.isnan(value):
        return "--"
    if math.isinf(value):
        return "$+\\infty$" if value > 0 else "$-\\infty$"
    return f"${value:+.{decimals}f}$"


def _midrule_groups(lines: list[str], table: pd.DataFrame, key: str):
    """Yield ``table``'s (value, block) groups by ``key``, appending a \\midrule to ``lines`` between them."""
    for index, group in enumerate(table.groupby(key, sort=True)):
        if index:
            lines.append(r"\midrule")
        yield group


def versus_paper_latex(table: pd.DataFrame) -> str:
    """The side-by-side table (booktabs): ours and the paper's mean ± SE, difference, z, verdict."""
    header = r"Environment & Model & Metric & Ours & Paper & Difference & $z$ & Verdict \\"
    lines = [r"\begin{tabular}{lllccrrl}", r"\toprule", header, r"\midrule"]
    for env, block in _midrule_groups(lines, table, "env"):
        previous = None
        for _, row in block.iterrows():
            metric = row["metric"]
            _, decimals, se_decimals, _ = METRICS[metric]
            env_cell = env_label(env) if previous is None else ""
            agent_cell = latex_escape(_label(row["agent"])) if row["agent"] != previous else ""
            if previous is not None and row["agent"] != previous:
                lines.append(r"\addlinespace")
            cells = [
                env_cell,
                agent_cell,
                latex_escape(METRIC_LABELS[metric]),
                format_mean_se(row["ours"], row["ours_se"], decimals, se_decimals),
                format_mean_se(row["paper"], row["paper_se"], decimals, se_decimals),
                format_signed(row["difference"], se_decimals),
                format_signed(row["z"], 2),
                latex_escape(row["verdict"]),
            ]
            lines.append(" & ".join(cells) + r" \\")
            previous = row["agent"]
    lines += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(lines) + "\n"


def _holds_text(value: object) -> str:
    """'holds', 'does not hold' or 'not checkable'."""
    if pd.isna(value):
        return "not checkable"
    return "holds" if bool(value) else "does not hold"


def claims_latex(claims: pd.DataFrame) -> str:
    """The claims table (booktabs): claim, environment, verdict and the numbers behind it."""
    lines = [
        r"\begin{tabular}{p{0.25\linewidth}llp{0.5\linewidth}}",
        r"\toprule",
        r"Claim & Environment & Verdict & Detail \\",
        r"\midrule",
    ]
    for claim, block in _midrule_groups(lines, claims, "claim"):
        for position, (_, row) in enumerate(block.iterrows()):
            statement = f"({latex_escape(claim)}) {latex_escape(row['statement'])}" if position == 0 else ""
            env = "all" if pd.isna(row["env"]) else env_label(int(row["env"]))
            cells = [statement, env, latex_escape(_holds_text(row["holds"])), latex_escape(row["detail"])]
            lines.append(" & ".join(cells) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(lines) + "\n"


def format_p(p: float) -> str:
    """A p-value to three decimals, '$<$0.001' below that, '--' when missing."""
    if pd.isna(p):
        return "--"
    return r"$<$0.001" if float(p) < 0.001 else f"{float(p):.3f}"


def _interval(low: float, high: float, decimals: int) -> str:
    """'$[-0.020, +0.040]$', or '--' when undefined."""
    if math.isnan(low) or math.isnan(high):
        return "--"
    return f"$[{low:+.{decimals}f}, {high:+.{decimals}f}]$"


def agent_comparison_latex(table: pd.DataFrame) -> str:
    """The agent-against-agent table of :func:`qspirl.evaluation.stats.compare_agents` (booktabs)."""
    header = (
        r"Environment & Comparison & Metric & $\Delta$ & 95\% CI (test episodes) & "
        r"95\% CI (training seeds) & Test & $p$ \\"
    )
    lines = [r"\begin{tabular}{lllrccll}", r"\toprule", header, r"\midrule"]
    for env, block in _midrule_groups(lines, table, "env"):
        previous = None
        for _, row in block.iterrows():
            pair = (row["agent_a"], row["agent_b"])
            decimals = METRICS[row["metric"]][1]
            if previous is not None and pair != previous:
                lines.append(r"\addlinespace")
            cells = [
                env_label(env) if previous is None else "",
                latex_escape(f"{_label(pair[0])} vs {_label(pair[1])}") if pair != previous else "",
                latex_escape(METRIC_LABELS[row["metric"]]),
                format_signed(row["delta"], decimals),
                _interval(row["episode_low"], row["episode_high"], decimals),
                _interval(row["seed_low"], row["seed_high"], decimals),
                latex_escape("McNemar" if row["test"] == "mcnemar" else row["test"]),
                format_p(row["p"]),
            ]
            lines.append(" & ".join(cells) + r" \\")
            previous = pair
    lines += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(lines) + "\n"
