# logger=many: TensorBoard, MLflow and W&B together (each as in its own option).
tensorboard: true
mlflow:
  tracking_uri: sqlite:///outputs/mlflow.db
  experiment: null
wandb:
  project: rllab3
  entity: null
  mode: offline
  dir: outputs
video: false
send_every: 100
