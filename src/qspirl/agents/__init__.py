"""What an agent is made of (paper §III-B), above :mod:`qspirl.env`: networks, hyperparameters, replay, exploration.

- :mod:`.hparams`: the hyperparameters of every agent, validated without torch; :mod:`.sizes`: their parameter counts;
- :mod:`.networks`: the four Q-networks (MLP, SNN, QMLP, QSNN) behind one factory;
- :mod:`.encoding`, :mod:`.spiking`, :mod:`.vqc`: Poisson encoding, LIF neurons, the variational circuit;
- :mod:`.replay`: the replay buffer; :mod:`.exploration`: Boltzmann exploration and its temperature.
"""
