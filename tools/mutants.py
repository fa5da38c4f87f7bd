"""
Run mutants: break the code one way at a time and show which tests catch each.

Used by tools/mutants_shift.py and tools/mutants_teeth.py, which list their mutants.
"""
import subprocess
import sys


def run(mutants, tests, names=(), first=False):
    """
    Apply each mutant ``(name, path, old, new)`` of ``names`` (all if none) in turn.

    Each replaces ``old`` by ``new`` once in ``path``, runs pytest on ``tests`` (up to the
    first failure with ``first``: a mutant can make the stepping chatter), prints the tests
    that failed, "survived" or "timed out", and restores the file.  Return 1 if one survived
    or timed out.
    """
    survived = 0
    for name, path, old, new in mutants:
        if names and name not in names:
            continue
        with open(path, encoding='utf-8') as f:
            src = f.read()
        assert old in src, name
        with open(path, 'w', encoding='utf-8') as f:
            f.write(src.replace(old, new, 1))
        try:
            r = subprocess.run([sys.executable, '-m', 'pytest', '-q', *(['-x'] if first else []),
                                '-p', 'no:warnings', '--tb=no', '-rf', *tests],
                               capture_output=True, text=True, timeout=900)
        except subprocess.TimeoutExpired:
            # undecided, not survived: a mutant can make stepping chatter, or the machine
            # is loaded; the run goes on with the next one
            print(f'{name}: timed out after 900 s (undecided)', flush=True)
            survived += 1
            continue
        finally:
            with open(path, 'w', encoding='utf-8') as f:
                f.write(src)
        failed = sorted({ln.split('::')[1].split(' ')[0] for ln in r.stdout.splitlines()
                         if ln.startswith('FAILED')})
        survived += not failed
        print(f"{name}: {', '.join(failed) if failed else 'survived'}", flush=True)
    return 1 if survived else 0
