# logger=tensorboard: TensorBoard event files in <run dir>/tensorboard/ (tensorboard --logdir outputs)
tensorboard: true
mlflow: null
wandb: null
video: false
send_every: 100
finish_timeout_s: 120
