# logger=wandb: Weights & Biases, offline by default (wandb sync outputs/wandb/offline-run-* later).
tensorboard: false
mlflow: null
wandb:
  project: rllab3
  entity: null        # null: your default entity (online only)
  mode: offline       # offline | online | disabled
  dir: outputs        # runs go to <dir>/wandb/, relative to the working directory
  timeout_s: 30       # online: wandb.init's limit and each HTTP request's (offline: none made)
video: false
send_every: 100
finish_timeout_s: 120
