#!/usr/bin/env bash
# Copy a run's best model with everything needed to use and reproduce it into
# models/<name>/ (default curriculum_sac_her): best_model.zip, best_model.config.yaml,
# evaluations.json, run_info.json, and COMMAND.md (the command that made it).
# Usage: bash scripts/bundle_model.sh RUN_DIR [NAME]
set -euo pipefail
cd "$(dirname "$0")/.."
run=${1:?usage: bundle_model.sh RUN_DIR [NAME]}; name=${2:-curriculum_sac_her}
dest=models/$name
for f in best_model.zip best_model.config.yaml evaluations.json run_info.json config.yaml; do
    [ -f "$run/$f" ] || { echo "bundle_model: $run/$f missing" >&2; exit 1; }
done
mkdir -p "$dest"
cp "$run/best_model.zip" "$run/best_model.config.yaml" "$run/evaluations.json" "$run/run_info.json" "$dest/"
python3 - "$run" "$dest" <<'PY'
import json, sys
run, dest = sys.argv[1], sys.argv[2]
info = json.load(open(f"{run}/run_info.json"))
ev = json.load(open(f"{run}/evaluations.json"))
cfg = open(f"{run}/config.yaml").read()
last = ev["evaluations"][-1]["step"] if ev["evaluations"] else 0
open(f"{dest}/COMMAND.md", "w").write(f"""# {dest}/best_model.zip

Made by (git revision {info['git_revision']}, started {info['started']}):

    {info['command']}

from run directory `{run}`; best evaluation at step {ev['best_step']} (success {ev['best_success']}),
run evaluated up to step {last} of {ev['steps']}. Versions: {json.dumps(info['versions'])}.

Config (`best_model.config.yaml`):

```yaml
{cfg}```
""")
PY
echo "bundled $run -> $dest"
