# A memoryless policy: the actor and the critic read the current observation only.
kind: mlp
window: 8          # unused by mlp (the history policy's window length)
