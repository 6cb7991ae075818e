#!/usr/bin/python3
"""Runs the h5py example of docs/output.md (its first python block) on a run folder, so that the
documented layout and the example stay true. Usage: run_doc_example.py docs/output.md RUN_DIR"""
import re
import sys

doc, run = sys.argv[1], sys.argv[2]
blocks = re.findall(r"```python\n(.*?)```", open(doc).read(), re.S)
if not blocks:
    sys.exit(f"{doc}: no python block")
sys.argv = ["example.py", run]
exec(compile(blocks[0], f"{doc} (python block)", "exec"), {"__name__": "__main__"})
