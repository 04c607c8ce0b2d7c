# MLflow: SQLite database and artifact folder at the project root (both gitignored).
# The environment variable MLFLOW_TRACKING_URI overrides both (e.g. a team server).
enabled: true
experiment: ddtp
db_file: mlflow.db
artifact_dir: mlartifacts
