# logger=many: TensorBoard, MLflow and W&B together (each as in its own option).
tensorboard: true
mlflow:
  tracking_uri: sqlite:///outputs/mlflow.db
  experiment: null
  timeout_s: 10
  retries: 2
wandb:
  project: rllab3
  entity: null
  mode: offline
  dir: outputs
  timeout_s: 30
video: false
send_every: 100
finish_timeout_s: 120
