"""The one LaTeX escaping helper every table and macro uses: plain text made safe for LaTeX text mode.

Every character LaTeX treats specially is escaped, so a label, a switch name or a backend name is
printed as it reads, whatever it contains.
"""

from __future__ import annotations

# fmt: off
#: Character → its LaTeX text-mode spelling.
_LATEX_SPECIALS: dict[str, str] = {
    "\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_", "{": r"\{",
    "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}", "<": r"\textless{}",
    ">": r"\textgreater{}", "|": r"\textbar{}",
}
# fmt: on


def latex_escape(text: str) -> str:
    """Plain text made safe for LaTeX text mode."""
    return "".join(_LATEX_SPECIALS.get(char, char) for char in str(text))
