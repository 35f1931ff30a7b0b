"""The hardware run (paper §IV-D): one test episode of a QSNN with its VQC on a Qiskit backend.

The classical layers run on the CPU; at every step the circuit runs on the backend and the action
is the argmax of the Q-values computed from the measured ⟨Z_i⟩, online, beside the exact branch
(the Q-table's rows). The noisy evaluation plays the Q-table realised on the backend on every test
seed. The rooms, one idea each:

- :mod:`.config`: the ``hardware`` section of the config (:class:`HardwareConfig`);
- :mod:`.exact`: the classical layers and the exact branch, drawn as the Q-table's;
- :mod:`.backends`: opening a backend, transpiling for it, the fake devices' local noise;
- :mod:`.runner`: the Estimator runs, and the set-up both runs share;
- :mod:`.episode`: the online episode (:func:`run_hardware_episode`);
- :mod:`.noisy`: the noisy Q-table over the test set (:func:`run_noisy_eval`);
- :mod:`.outputs`: Parquet, JSON, LaTeX and the figure;
- :mod:`.backend_names`: which backend names a config may give, checked without Qiskit;
- :mod:`.circuit_figure`, :mod:`.noisy_figure`: the transpiled circuit and the noisy evaluation drawn.

The modules that run circuits need the ``hardware`` extra: without Qiskit, importing one is a
MissingExtraError naming ``pip install 'qspirl[hardware]'`` (:mod:`.qiskit_extra`); the
configuration and the backend names stay importable without it, for planning.
"""
