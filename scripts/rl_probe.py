"""What scripts/rl-view-probe and scripts/rl-plan-probe share: a server config copied elsewhere,
and the per-policy figures of `tevir-rl trace` files (docs/rl.md, "Traces")."""
import json
import os
import re


def config_with_absolute_bundle(path):
    """The text of the server config at `path` with a relative `bundle:` made absolute, so that a
    copy of it written to another folder names the same bundle."""
    text = open(path).read()
    base = os.path.dirname(os.path.abspath(path))
    return re.sub(r'^bundle: (?!/)(.*)$',
                  lambda m: 'bundle: ' + os.path.normpath(os.path.join(base, m.group(1))),
                  text, flags=re.M)


def success_term_steps(rewarded, alpha, pointer):
    """Steps whose r_prog holds the success term: r_prog minus its alpha part > 0.5. The alpha
    part is alpha * h*, or alpha * (M_{t+1} - 1) under `progress_from: pointer`; a trace's m is
    M_t, so M_{t+1} is the next step's m, and the last step (no next m) is left out."""
    if not pointer:
        return sum(1 for s in rewarded if s["prog"] - alpha * s["h_star"] > 0.5)
    return sum(1 for s, n in zip(rewarded, rewarded[1:]) if s["prog"] - alpha * (n["m"] - 1) > 0.5)


def step_total(s, alpha=None, served_alpha=0.125):
    """A rewarded step's TeViR reward, or with `alpha` the same step paid alpha·h* instead of the
    served served_alpha·h*. Exact: the weight changes no M (the pointer depends on theta only)."""
    if alpha is None:
        return s.get('total', 0.0)
    return s['total'] + (alpha - served_alpha) * s['h_star']


def trace_stats(paths, recorded=None, alpha=None, served_alpha=0.125):
    """Means over every episode of the trace files `paths`: success, r_dist over all rewarded
    steps (`every`) and over steps 50-150 (`late`), the reward and h* over steps 50-150
    (`late_total`, `late_h_star`), final M and TeViR return. With `recorded` (the episodes a
    replay policy replayed, by seed), `stray` is the largest difference between a replayed state
    and the recorded one. With `alpha`, the rewards are rescored as step_total does."""
    every, late, late_total, late_h = [], [], [], []
    final_m, ret, success, stray = [], [], [], 0.0
    for path in paths:
        for line in open(path):
            e = json.loads(line)
            steps = e['steps']
            held = [s for s in steps[50:151] if s.get('rewarded')]
            every += [s['dist'] for s in steps[1:] if s.get('rewarded')]
            late += [s['dist'] for s in held]
            late_total += [step_total(s, alpha, served_alpha) for s in held]
            late_h += [s['h_star'] for s in held]
            final_m.append(max([s.get('m', 1) for s in steps[1:]] or [1]))
            ret.append(sum(step_total(s, alpha, served_alpha) for s in steps[1:]
                           if s.get('rewarded')))
            success.append(e['success'])
            if recorded:
                for a, b in zip(steps, recorded[e['seed']]['steps']):
                    stray = max(stray, max(abs(x - y) for x, y in zip(a['state'], b['state'])))
    mean = lambda v: sum(v) / len(v) if v else float('nan')
    return {'every': mean(every), 'late': mean(late), 'late_total': mean(late_total),
            'late_h_star': mean(late_h), 'final_m': mean(final_m), 'ret': mean(ret),
            'success': mean(success), 'stray': stray}
