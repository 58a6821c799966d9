# A recurrent policy: the actor's first layer is a GRU of network.hidden[0] units over the
# observation and the previous step's observation and action (torchrl.modules.GRUModule), its
# state carried between steps; PPO trains it on whole rows of each batch in recurrent mode.
kind: recurrent
