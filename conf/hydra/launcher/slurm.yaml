# rllab3 on a SLURM cluster: hydra-submitit-launcher's `submitit_slurm` (pip install -e '.[cluster]')
# with what a sweep of small CPU jobs needs. Select it with `hydra/launcher=slurm`; every key can
# be overridden, e.g. hydra.launcher.partition=cpu hydra.launcher.timeout_min=600.
# The plugin's own `hydra/launcher=submitit_slurm` stays available with the plugin's defaults.
defaults:
  - submitit_slurm

# The plugin's SlurmLauncher, with sbatch's refusals and jobs SLURM killed as one line (exit 2/1)
_target_: hydra_plugins.rllab3_launcher.slurm_launcher.SlurmLauncher

partition: null         # null: the cluster's default partition
timeout_min: 240        # SLURM's time limit per job; a job stopped by it resumes on the next run
cpus_per_task: ${threads}  # one job, `threads` cores: the job pins torch/OMP/MKL/JAX to them
mem_gb: 4
array_parallelism: 64   # at most this many jobs of the sweep run at once
setup: []               # shell lines before each job, e.g. ["module load python/3.11"]
