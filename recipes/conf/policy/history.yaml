# A window policy: the actor and the critic also read the last `window` observations and actions
# (torchrl_prorl.history), carried between steps as TorchRL carries a recurrent state.
kind: history
