# MLflow: SQLite database and artifact folder at the project root (both gitignored).
# The environment variable MLFLOW_TRACKING_URI overrides both (e.g. a team server).
enabled: true
deferred: true                # a stage's run is spooled and written by a detached process while the next
                              # stage runs (ddtp.tracking; `python -m ddtp.tracking flush` waits for it)
experiment: ddtp
db_file: mlflow.db
artifact_dir: mlartifacts
