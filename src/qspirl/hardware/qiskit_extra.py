"""Imported first by every hardware module that imports Qiskit: without the ``hardware`` extra, a MissingExtraError.

The error names ``pip install 'qspirl[hardware]'`` instead of a bare ModuleNotFoundError deep in Qiskit.
"""

from ..errors import import_extra

for _module in ("qiskit", "qiskit_aer", "qiskit_ibm_runtime"):
    import_extra(_module, "hardware", "the hardware run (qspirl.hardware)")
del _module
