# logger=mlflow: MLflow, offline by default in a local SQLite store (mlflow ui
# --backend-store-uri sqlite:///outputs/mlflow.db); artifacts beside it in outputs/mlflow-artifacts/.
tensorboard: false
mlflow:
  tracking_uri: sqlite:///outputs/mlflow.db  # relative to the working directory, like outputs/
  experiment: null    # null: a sweep's <experiment_name>/<time>, a single run's "rllab3"
  timeout_s: 10       # a tracking server's every HTTP request (MLFLOW_HTTP_REQUEST_TIMEOUT)
  retries: 2          # ... tried again this many times (MLFLOW_HTTP_REQUEST_MAX_RETRIES)
wandb: null
video: false
send_every: 100
finish_timeout_s: 120
