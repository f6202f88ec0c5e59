from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
REAL_BAGS = REPO / 'bags' / 'real'
