"""The README's first python block runs as written from the repository root."""

import os
import re
import subprocess
import sys

from conftest import SOURCE_DIR, shared_data


def test_readme_example_segments_and_detects(tmp_path):
    shared_data("tum-fr3-cabinet-cubeslam")
    readme = (SOURCE_DIR / "README.md").read_text()
    block = re.search(r"```python\n(.*?)```", readme, re.S).group(1)
    script = tmp_path / "example.py"
    script.write_text(block)
    run = subprocess.run([sys.executable, str(script)], cwd=SOURCE_DIR, env=os.environ,
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert re.match(r"frame 0: \d+ segments", lines[0])
    assert sum("file_cabinet" in line for line in lines) > 10
