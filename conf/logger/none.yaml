# logger=none (the default): the CSVs of the run directory only. Every option lists every key,
# so that any of them can be set on the command line (logger=mlflow logger.tensorboard=true).
# The schema and the checks are rllab3.config.LoggerConfig; the trackers rllab3.tracking.
tensorboard: false  # TensorBoard event files in <run dir>/tensorboard/
mlflow: null        # a mapping turns MLflow on (logger=mlflow)
wandb: null         # a mapping turns Weights & Biases on (logger=wandb)
video: false        # attach the test episode as an mp4 to mlflow / wandb (needs one of them)
send_every: 100     # training episodes between two sends to the trackers (rows are buffered)
finish_timeout_s: 120  # at the run's end, the sender's time to send what is left (then a line
                       # per tracker says what was not sent, and the run ends as it would)
