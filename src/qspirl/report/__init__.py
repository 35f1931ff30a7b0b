"""What the paper and the reproduction report print, above :mod:`qspirl.evaluation`: tables, figures, macros, the PDF.

- :mod:`.tables`: the main, seed and hyperparameter tables; :mod:`.hparams_table`: the fixed hyperparameters;
- :mod:`.paper_results`: the paper's own numbers; :mod:`.paper_comparison`: ours against them, claim by claim;
- :mod:`.figures`, :mod:`.training_figure`, :mod:`.seed_figure`: the figures;
- :mod:`.macros`: the report's numbers as LaTeX macros; :mod:`.latex_document`: the report's sections and PDF;
- :mod:`.latex`: the one LaTeX escaping helper.
"""
