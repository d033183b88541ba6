# Sourced by the bench scripts once `tools` (../shared/tools) is set: sets `py`, the Python of
# the evaluation venv (UNFOLD_EVAL_ENV, else ~/.cache/unfold-eval), which atlas_eval.py and
# xatlas run in, and makes the venv with setup_eval_env.sh when it is missing.
eval_env=${UNFOLD_EVAL_ENV:-$HOME/.cache/unfold-eval}
[ -x "$eval_env/bin/python" ] || bash "$tools/setup_eval_env.sh" "$eval_env"
py=$eval_env/bin/python
