# A memoryless policy: the actor and the critic read the current observation only.
kind: mlp
