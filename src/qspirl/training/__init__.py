"""Training the agents (paper §III-C), above :mod:`qspirl.agents`.

- :mod:`.config`: the training hyperparameters (:class:`~.config.TrainConfig`) and seed streams;
- :mod:`.dqn`, :mod:`.tabular`: the DQN learner and the tabular Q-learner, which both read it;
- :mod:`.trainer`: one training run, its checkpoints and outputs;
- :mod:`.qtable`: a trained network converted to its Q-table, and the Q-table's greedy policy.
"""
