"""What the integration tests read from the repository itself (not from an install)."""
import ast
import pathlib

REPO = pathlib.Path(__file__).resolve().parents[2]


def console_scripts() -> dict:
    """The CONSOLE_SCRIPTS literal of nlg_sim_pkg/setup.py, as {executable: 'module:function'}."""
    tree = ast.parse((REPO / 'nlg_sim_pkg' / 'setup.py').read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == 'CONSOLE_SCRIPTS' for t in node.targets):
            entries = ast.literal_eval(node.value)
            return dict((part.strip() for part in e.split('=', 1)) for e in entries)
    raise AssertionError('nlg_sim_pkg/setup.py has no CONSOLE_SCRIPTS list')
