# @package _global_
# The run directory is checked, locked and (overwrite=true) cleared before Hydra writes
# .hydra/ and its log into it, so that a refused command leaves the run there as it was
# (prorl_recipes.rundir).
hydra:
  callbacks:
    run_dir:
      _target_: prorl_recipes.rundir.RunDirGuard
