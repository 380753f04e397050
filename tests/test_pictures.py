"""pictures.py: telemetry on hand-made weights, the runs it draws, and every picture as a PNG."""
import json
import os
import struct
import subprocess
import sys

import numpy as np
import pytest

import envs_nav
import nes
from machinery import pool
from machinery import config
from machinery import experiment
from reproduce import pictures

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TINY = ["--pretrain-generations", "3", "--generations", "4", "--horizon", "20", "--pop", "4",
        "--workers", "1", "--quiet"]


def png_size(path):
    """(width, height) of a PNG file, after checking its signature and IHDR chunk."""
    with open(path, "rb") as fh:
        head = fh.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    assert head[12:16] == b"IHDR"
    return struct.unpack(">II", head[16:24])


# ---------------------------------------------------------------- telemetry
def test_effective_sample_size_on_hand_made_weights():
    ess = pictures.effective_sample_size
    assert ess(np.ones(8)) == pytest.approx(8.0)                 # all equal: m
    assert ess([16.0] + [0.0] * 15) == pytest.approx(1.0)        # one instance has all
    assert ess([2.0, 2.0, 0.0, 0.0]) == pytest.approx(2.0)
    assert ess([3.0, 1.0]) == pytest.approx(16 / 10)             # (3+1)^2 / (9+1)
    assert ess([30.0, 10.0]) == pytest.approx(1.6)               # scale-free


def test_cosine_on_hand_made_vectors():
    assert pictures.cosine(np.array([1.0, 0.0]), np.array([0.0, 2.0])) == pytest.approx(0.0)
    assert pictures.cosine(np.array([1.0, 2.0]), np.array([2.0, 4.0])) == pytest.approx(1.0)
    assert pictures.cosine(np.array([1.0, 2.0]), np.array([-1.0, -2.0])) == pytest.approx(-1.0)
    assert pictures.cosine(np.array([1.0, 1.0]), np.array([1.0, 0.0])) == pytest.approx(2 ** -0.5)
    assert np.isnan(pictures.cosine(np.zeros(2), np.ones(2)))


def test_inverse_temperatures_follow_the_schedule():
    sched = config.parse_config(["--case", "1"])   # 1/rho_N 10 -> 0 over 200/3, 1/rho_Qu 0.5 -> 0 over 200
    it = pictures.inverse_temperatures
    assert it("ca", sched, 0) == {}
    assert it("n", sched, 0) == {"inv_rho_n": pytest.approx(10.0)}
    assert it("qu", sched, 100) == {"inv_rho_q": pytest.approx(0.25)}
    mix = it("mix", sched, 20)
    assert mix["inv_rho_n"] == pytest.approx(10 * (1 - 20 / (200 / 3)))
    assert mix["inv_rho_q"] == pytest.approx(0.5 * (1 - 20 / 200))
    assert it("n", sched, 70) == {"inv_rho_n": 0.0}          # past the window: rho = inf
    literal = config.parse_config(["--case", "1", "--mixing", "literal"])
    assert set(it("mix", literal, 0)) == {"inv_rho_q"}       # eq. (18) has one temperature


def test_telemetry_row_from_a_hand_made_generation():
    grad = np.array([1.0, 0.0, 0.0])
    eps = np.zeros((4, 3))
    eps[0] = [1.0, 1.0, 0.0]                   # eq. (8): u @ eps / (m sigma) = (1, 1, 0)
    info = dict(r_theta=-3.0, w=np.array([4.0, 0.0, 0.0, 0.0]), grad=grad, eps=eps,
                u=np.array([1.0, 0.0, 0.0, 0.0]), sigma=0.25)
    row = pictures.telemetry(7, info, {"inv_rho_q": 0.5})
    assert row == dict(g=7, r_theta=-3.0, ess=pytest.approx(1.0), max_w=4.0,
                       cos=pytest.approx(2 ** -0.5), inv_rho_q=0.5)


# ---------------------------------------------------------------- the runs
@pytest.fixture(scope="module")
def case1(tmp_path_factory):
    cfg = config.parse_config(["--case", "1", *TINY, "--out", str(tmp_path_factory.mktemp("c1"))])
    return cfg, pictures.observe(cfg, ["ca", "n", "qu", "mix"], snapshots={0, 2})


def test_experiment_is_the_run_of_run_py(case1, tmp_path):
    """The pictures show run.py's run: same tasks, same theta*, same adaptation returns."""
    cfg, res = case1
    out = tmp_path / "run"
    run_cfg = config.parse_config(["--case", "1", *TINY, "--metric", "all", "--out", str(out),
                                       "--cache", cfg.cache or os.path.join(cfg.out, "cache")])
    experiment.run(run_cfg, log=lambda m: None)
    for metric in ("ca", "mix"):
        with open(experiment.result_path(run_cfg, metric, 1)) as fh:
            saved = json.load(fh)
        assert saved["tasks"] == [t.tolist() for t in res["tasks"]]
        assert saved["returns"] == res["runs"][metric]["returns"]
        assert saved["population"]["max_weight"] == [r["max_w"] for r in res["runs"][metric]["rows"]]
    with pool.Evaluator(experiment.env_factory(cfg.case, cfg.horizon), 1) as ev:
        theta_star, _, _ = experiment.pretrained(run_cfg, ev, res["tasks"][0], lambda m: None)
    np.testing.assert_array_equal(theta_star, res["theta_star"])


def test_telemetry_of_a_run(case1):
    cfg, res = case1
    for metric, r in res["runs"].items():
        assert [row["g"] for row in r["rows"]] == list(range(cfg.generations))
        ess = np.array([row["ess"] for row in r["rows"]])
        assert np.all((ess >= 1 - 1e-9) & (ess <= cfg.pop + 1e-9))
        assert set(r["thetas"]) == {0, 2, cfg.generations} and set(r["populations"]) == {0, 2}
        assert r["populations"][0]["b"].shape == (cfg.pop, cfg.horizon, 2)
    ca = res["runs"]["ca"]["rows"]
    assert all(row["ess"] == pytest.approx(cfg.pop) and row["cos"] == pytest.approx(1.0) for row in ca)
    qu = res["runs"]["qu"]["rows"]          # 1/rho_Qu = 0.5 at g = 0: the weights are not all 1
    assert qu[0]["ess"] < cfg.pop - 1e-6 and qu[0]["cos"] < 1 - 1e-9
    # generation 0 starts every metric from theta* with the same noise: one population
    np.testing.assert_array_equal(res["runs"]["n"]["populations"][0]["b"],
                                  res["runs"]["mix"]["populations"][0]["b"])


def test_figures_have_their_panels(case1):
    cfg, res = case1
    env, tasks, b_star = res["env"], res["tasks"], res["b_star"]
    r = res["runs"]["mix"]
    traces = {g: pictures.behaviour_of(env, r["thetas"][g], tasks[1]) for g in (0, 2)}
    np.testing.assert_allclose(traces[0][-1], nes.rollout(env, res["theta_star"])[1][-1])
    fig, axes = pictures.map_figure(env, tasks, b_star, traces, "mix")
    assert len(axes) == 2 == len(fig.axes)
    assert len(axes[1].get_lines()) == 1 + 2 + 2          # S and G markers, b*, 2 generations
    pop = r["populations"][2]
    w = pictures.population_weights(cfg, b_star, 2, pop["f"], pop["b"])
    assert set(w) == {"n", "qu", "mix"} and all(v.sum() == pytest.approx(cfg.pop) for v in w.values())
    fig, axes = pictures.population_figure(env, tasks[1], b_star, 2, pop["b"], w)
    assert len(axes) == 3 and len(fig.axes) == 6           # three panels, one colour bar each
    assert len(axes[0].get_lines()) == 2 + 1 + cfg.pop     # S, G, b*, one line an instance
    fig, axes = pictures.telemetry_figure({m: x["rows"] for m, x in res["runs"].items()}, "t")
    assert len(axes) == 4 == len(fig.axes)
    assert len(axes[2].get_lines()) == 4                   # n: 1, qu: 1, mix: 2 temperatures
    pictures._plt().close("all")


def test_world_draws_the_square_and_the_puddles():
    import matplotlib.patches
    plt = pictures._plt()
    env = envs_nav.make(2)
    fig, ax = plt.subplots()
    pictures.draw_world(ax, env, np.array([0.05, -0.02]), "")
    (square,) = ax.patches
    xy = square.get_xy()
    assert np.allclose(xy.min(axis=0), [-0.25, -0.32]) and np.allclose(xy.max(axis=0), [0.35, 0.28])
    env = envs_nav.make(3)
    task = env.sample_task(np.random.default_rng(1))
    fig, ax = plt.subplots()
    pictures.draw_world(ax, env, task, "")
    assert [type(p) for p in ax.patches] == [matplotlib.patches.Circle] * 3
    assert sorted(p.radius for p in ax.patches) == [0.1, 0.15, 0.2]
    assert np.allclose(sorted(tuple(p.center) for p in ax.patches),
                       sorted(map(tuple, task[:6].reshape(3, 2))))
    plt.close("all")


# ---------------------------------------------------------------- the command line
def test_cli_saves_every_navigation_picture(tmp_path, monkeypatch, capsys):
    save = tmp_path / "pics"
    monkeypatch.chdir(ROOT)           # python -m reproduce.pictures ..., in this process (the one below: a real one)
    assert pictures.main(["--case", "2", *TINY, "--metrics", "n", "mix", "--out", str(tmp_path), "--save", str(save)]) \
        in (0, None), capsys.readouterr().err
    names = {"case2_map_n_seed0.png": (1100, 550), "case2_map_mix_seed0.png": (1100, 550),
             "case2_population_gen0_n_seed0.png": (1650, 506),
             "case2_telemetry_seed0.png": (1100, 715)}
    for name, (width, height) in names.items():
        assert png_size(save / name) == (width, height), name
        assert os.path.getsize(save / name) > 20_000        # not a blank canvas
    assert (save / "case2_telemetry_seed0.json").exists()


def test_robot_pictures(tmp_path):
    cfg = config.parse_config(["--case", "hopper", *TINY, "--horizon", "10", "--out", str(tmp_path)])
    saved = pictures.make_pictures(cfg, ["qu"], str(tmp_path / "pics"))
    assert [os.path.basename(s) for s in saved] == [
        "hopper_xpos_qu_seed0.png", "hopper_population_gen0_qu_seed0.png",
        "hopper_telemetry_seed0.png"]
    for path in saved:
        png_size(path)
    env = experiment.env_factory("hopper", 10)()
    offsets = {0: np.linspace(0, 0.1, 10), 4: np.linspace(0, 0.2, 10)}
    fig, axes = pictures.xpos_figure(env.dt, [0.3, 0.8], offsets[0], offsets, "qu", "hopper")
    assert len(axes) == 2 == len(fig.axes)
    t, vt = axes[1].get_lines()[0].get_data()                # the goal velocity's line
    np.testing.assert_allclose(vt, 0.8 * t)
    np.testing.assert_allclose(np.diff(t), env.dt)
    pictures._plt().close("all")


@pytest.mark.parametrize("args, says", [
    (["--table", "4"], "--table does not apply to python -m reproduce.pictures"),
    (["--metric", "qu"], "--metric does not apply"),
    (["--changes", "3"], "--changes does not apply"),
    (["--resume"], "--resume does not apply"),
    (["--baseline", "robust"], "--baseline does not apply"),
    (["--pop", "3"], "--pop must be even (antithetic pairs), got 3"),
    (["--lr", "-inf"], "--lr must be a positive number, got -inf"),
    (["--metrics", "fs"], "invalid choice: 'fs'"),
])
def test_pictures_speak_as_themselves_and_refuse_flags_that_do_not_apply(args, says, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(pictures, "observe", lambda *a, **kw: pytest.fail("a run started"))
    with pytest.raises(SystemExit) as stop:
        pictures.main([*args, "--out", str(tmp_path), "--save", str(tmp_path / "pics")])
    err = capsys.readouterr().err
    assert stop.value.code == 2 and err.count("\n") == 1, err
    assert err.startswith("python -m reproduce.pictures: error: ") and says in err, err


def test_an_unwritable_save_is_refused_before_any_work(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(pictures, "observe", lambda *a, **kw: pytest.fail("a run started"))
    (tmp_path / "file").write_text("")
    with pytest.raises(SystemExit) as stop:
        pictures.main(["--out", str(tmp_path), "--save", str(tmp_path / "file" / "pics")])
    err = capsys.readouterr().err
    assert stop.value.code == 2 and err.count("\n") == 1, err
    assert f"--save {tmp_path / 'file' / 'pics'}: cannot write there ({tmp_path / 'file'} is a file" in err, err
    assert sorted(os.listdir(tmp_path)) == ["file"]                  # nothing made


def test_a_full_standard_output_is_one_warning_after_the_pictures_are_saved(tmp_path):
    with open("/dev/full", "w") as full:
        p = subprocess.run([sys.executable, "-m", "reproduce.pictures", "--case", "1", *TINY, "--metrics", "n",
                            "--out", str(tmp_path), "--save", str(tmp_path / "pics")],
                           cwd=ROOT, stdout=full, stderr=subprocess.PIPE, text=True, timeout=120)
    assert p.returncode == 1 and p.stderr.count("\n") == 1 and "Traceback" not in p.stderr, p.stderr
    assert p.stderr.startswith("python -m reproduce.pictures: warning: cannot write to standard output")
    assert (tmp_path / "pics" / "case1_telemetry_seed0.png").exists()
