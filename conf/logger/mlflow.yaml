# logger=mlflow: MLflow, offline by default in a local SQLite store (mlflow ui
# --backend-store-uri sqlite:///outputs/mlflow.db); artifacts beside it in outputs/mlflow-artifacts/.
tensorboard: false
mlflow:
  tracking_uri: sqlite:///outputs/mlflow.db  # relative to the working directory, like outputs/
  experiment: null    # null: a sweep's <experiment_name>/<time>, a single run's "rllab3"
wandb: null
video: false
send_every: 100
