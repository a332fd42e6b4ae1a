"""Every user error raises sidt.ConfigError with a message naming the problem."""

import networkx as nx
import numpy as np
import pytest

import sidt
from sidt import ConfigError
from tests.helpers import PAPER_LAPLACIAN

PATH = np.array([[0, 1, 0], [1, 0, 1], [0, 1, 0]], float)


@pytest.fixture(scope="module")
def base():
    return sidt.scenarios.load("paper-convex", t_end=1.0, final_window=0.5)


def test_config_error_is_sidt_error_and_value_error():
    assert issubclass(ConfigError, sidt.SidtError) and issubclass(ConfigError, ValueError)


# ------------------------------------------------------------------ networks
def test_non_square():
    with pytest.raises(ConfigError, match="must be square"):
        sidt.Network.from_adjacency(np.ones((2, 3)))
    with pytest.raises(ConfigError, match="laplacian must be square"):
        sidt.Network.from_laplacian(np.ones((3, 2)))


def test_non_finite():
    A = PATH.copy()
    A[0, 1] = np.nan
    with pytest.raises(ConfigError, match="non-finite"):
        sidt.Network.from_adjacency(A)
    L = PAPER_LAPLACIAN.copy()
    L[0, 0] = np.inf
    with pytest.raises(ConfigError, match="non-finite"):
        sidt.Network.from_laplacian(L)


def test_self_loop():
    A = PATH.copy()
    A[1, 1] = 2.0
    with pytest.raises(ConfigError, match=r"self-loop at node 1"):
        sidt.Network.from_adjacency(A)
    with pytest.raises(ConfigError, match=r"self-loop at node 2"):
        sidt.Network.from_edges(3, [(0, 1), (2, 2), (1, 2)])
    G = nx.path_graph(3)
    G.add_edge(0, 0)
    with pytest.raises(ConfigError, match=r"self-loop at node 0"):
        sidt.Network.from_networkx(G)


def test_negative_weight():
    A = PATH.copy()
    A[0, 1] = A[1, 0] = -1.0
    with pytest.raises(ConfigError, match="negative"):
        sidt.Network.from_adjacency(A)
    with pytest.raises(ConfigError, match="negative"):
        sidt.Network.from_edges(3, [(0, 1, -2.0), (1, 2)])


def test_laplacian_positive_off_diagonal():
    L = np.array([[-1.0, 1.0, 0], [1.0, -2.0, 1.0], [0, 1.0, -1.0]])
    with pytest.raises(ConfigError, match="is positive: the edge weight would be negative"):
        sidt.Network.from_laplacian(L)


def test_asymmetric():
    A = np.array([[0, 1, 0], [2, 0, 1], [0, 1, 0]], float)
    with pytest.raises(ConfigError, match=r"not symmetric: entry \[0,1\] = 1 but \[1,0\] = 2"):
        sidt.Network.from_adjacency(A)
    L = PAPER_LAPLACIAN.copy()
    L[0, 1], L[0, 0] = -2.0, 4.0  # row sum still 0, but L[0,1] != L[1,0]
    with pytest.raises(ConfigError, match=r"not symmetric: entry \[0,1\] = -2 but \[1,0\] = -1"):
        sidt.Network.from_laplacian(L)


def test_laplacian_row_sum():
    L = PAPER_LAPLACIAN.copy()
    L[2, 2] = 3.0
    with pytest.raises(ConfigError, match="row 2 sums to 1"):
        sidt.Network.from_laplacian(L)


def test_disconnected():
    A = np.zeros((4, 4))
    A[0, 1] = A[1, 0] = A[2, 3] = A[3, 2] = 1.0
    msg = r"disconnected graph \(2 components; node 2 cannot be reached from node 0\)"
    with pytest.raises(ConfigError, match=msg):
        sidt.Network.from_adjacency(A)
    with pytest.raises(ConfigError, match=r"disconnected graph \(3 components"):
        sidt.Network.from_edges(5, [(0, 1), (2, 3)])
    L = np.diag([1.0, 1.0, 0.0])
    L[0, 1] = L[1, 0] = -1.0
    with pytest.raises(ConfigError, match="node 2 cannot be reached from node 0"):
        sidt.Network.from_laplacian(L)


def test_zero_weight_edge_does_not_connect():
    with pytest.raises(ConfigError, match="disconnected"):
        sidt.Network.from_edges(3, [(0, 1, 1.0), (1, 2, 0.0)])


def test_single_node():
    with pytest.raises(ConfigError, match="single node"):
        sidt.Network.from_adjacency([[0.0]])
    with pytest.raises(ConfigError, match="single node"):
        sidt.Network.from_edges(1, [])


def test_directed_networkx():
    with pytest.raises(ConfigError, match="graph is directed"):
        sidt.Network.from_networkx(nx.DiGraph([(0, 1), (1, 0)]))


def test_edges_out_of_range():
    with pytest.raises(ConfigError, match="outside 0..2"):
        sidt.Network.from_edges(3, [(0, 3)])


def test_valid_constructors_agree():
    # not an error case: the four constructors build the same graph
    L = PAPER_LAPLACIAN
    a = sidt.Network.from_laplacian(L)
    b = sidt.Network.from_adjacency(np.diag(np.diag(L)) - L)
    c = sidt.Network.from_edges(5, [(0, 1), (0, 2), (0, 3), (1, 2), (3, 4)])
    G = nx.Graph([(0, 1), (0, 2), (0, 3), (1, 2), (3, 4)])
    d = sidt.Network.from_networkx(G)
    for net in (a, b, c, d):
        assert net.n == 5
        np.testing.assert_array_equal(net.laplacian().toarray(), L)
        np.testing.assert_array_equal(net.adjacency().toarray(), np.diag(np.diag(L)) - L)


# ------------------------------------------------------------------ problems
def test_plant_node_count_mismatch(base):
    with pytest.raises(ConfigError, match="plant has parameters for 4 nodes but the network has 5"):
        sidt.Problem(base.network, sidt.plants.paper(4), base.costs)


def test_costs_node_count_mismatch(base):
    with pytest.raises(ConfigError, match="costs are given for 6 nodes but the network has 5"):
        sidt.Problem(base.network, base.plant, sidt.costs.quadratic_scalar(6, 1.0, 0.0))


def test_negative_delay(base):
    with pytest.raises(ConfigError, match="delay must be a finite number >= 0"):
        base.with_(delay=-0.01)
    with pytest.raises(ConfigError, match="delay must be a finite number >= 0"):
        base.with_(delay=float("nan"))


def test_dt_larger_than_delay(base):
    with pytest.raises(ConfigError, match="dt = 0.01 is larger than the delay 0.005"):
        sidt.simulate(base.with_(delay=0.005), dt=0.01)


def test_t_end_not_multiple_of_dt(base):
    with pytest.raises(ConfigError, match=r"t_end = 1.0005 is not a multiple of dt = 0.001"):
        sidt.simulate(base.with_(t_end=1.0005))
    with pytest.raises(ConfigError, match=r"final_window = 0.5 is not a multiple of dt = 0.2"):
        sidt.simulate(base, dt=0.2)


def test_bad_switch(base):
    with pytest.raises(ConfigError, match="controller.switch must be one of sign, sat; got 'tanh'"):
        sidt.SIDT(switch="tanh")
    with pytest.raises(ConfigError, match="controller.switch"):
        base.with_(switch="tanh")


@pytest.mark.parametrize("kwargs, text", [
    (dict(theta=0.0), "controller.theta must be > 0"),
    (dict(theta=-1.0), "controller.theta must be > 0"),
    (dict(k0=0.0), "controller.k0 must be > 0"),
    (dict(eps=-1.0), "controller.eps must be >= 0"),
    (dict(sigma=0.0), "controller.sigma must be > 0"),
    (dict(k0=float("inf")), "controller.k0 must be a finite number"),
])
def test_non_positive_gains(kwargs, text):
    with pytest.raises(ConfigError, match=text):
        sidt.SIDT(**kwargs)


def test_bad_history_shape(base):
    with pytest.raises(ConfigError, match=r"history must have shape \(5, 1\) or \(5,\)"):
        base.with_(history=[1.0, 2.0, 3.0])
    with pytest.raises(ConfigError, match="non-finite"):
        base.with_(history=[1.0, 2.0, np.nan, 0.0, 0.0])
    with pytest.raises(ConfigError, match=r"history\(-?0\) must have shape"):
        base.with_(history=sidt.History.from_function(lambda s: np.zeros(3)))


def test_bad_method_name(base):
    with pytest.raises(ConfigError, match="method must be one of euler, heun, rk4, bs23; got 'rk45'"):
        sidt.SolverOptions(method="rk45")
    with pytest.raises(ConfigError, match="method must be one of euler, heun, rk4"):
        sidt.simulate(base, method="rk45")


def test_bad_solver_numbers():
    with pytest.raises(ConfigError, match="solver.dt must be > 0, got 0"):
        sidt.SolverOptions(dt=0.0)


def test_unknown_toml_key(tmp_path):
    src = sidt.scenarios.path_of("paper-convex").read_text()
    bad = src.replace("[plant]\n", "[plant]\nbogus = 3\n")
    assert bad != src
    path = tmp_path / "bad.toml"
    path.write_text(bad)
    with pytest.raises(ConfigError, match=r"unknown key 'bogus' in \[plant\]; valid keys: a, b, coefficient, kind"):
        sidt.config.load_toml(path)
    with pytest.raises(ConfigError, match=r"unknown key 'bogus' in \[plant\]"):
        sidt.scenarios.load(str(path))


def test_unknown_key_in_dict():
    with pytest.raises(ConfigError, match=r"unknown key 'nodes' in \[network\]; valid keys: adjacency, edges, laplacian, n"):
        sidt.config.problem_from_dict({"network": {"nodes": 3}, "costs": {"kind": "table2"}})
    with pytest.raises(ConfigError, match=r"unknown key 'colour' in \[top level\]"):
        sidt.config.problem_from_dict({"colour": 1})


def test_toml_file_missing(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        sidt.config.load_toml(tmp_path / "nope.toml")


def test_unknown_scenario_name():
    with pytest.raises(ConfigError, match="unknown scenario 'paper-foo'"):
        sidt.scenarios.load("paper-foo")


def test_history_input_invalid(base):
    with pytest.raises(ConfigError, match="history_input must be one of feedback, zero; got 'hold'"):
        base.with_(history_input="hold")


def test_final_window_larger_than_t_end(base):
    with pytest.raises(ConfigError, match=r"final_window must be in \(0, t_end = 1\], got 2"):
        base.with_(final_window=2.0)


def test_unknown_problem_field(base):
    with pytest.raises(ConfigError, match="unknown Problem field"):
        base.with_(horizon=3.0)


def test_save_options(base):
    with pytest.raises(ConfigError, match="not both"):
        sidt.simulate(base, save_every=2, save_times=[0.0])
    with pytest.raises(ConfigError, match="save_every must be a positive integer"):
        sidt.simulate(base, save_every=0)
    with pytest.raises(ConfigError, match=r"save_times must lie in \[0, t_end\]"):
        sidt.simulate(base, save_times=[0.0, 2.0])


def test_control_input_shape(base):
    with pytest.raises(ConfigError, match=r"y must have shape \(5, 1\)"):
        sidt.control_input(base, np.zeros(5))


def test_linear_plant_zero_gain():
    with pytest.raises(ConfigError, match=r"plant.b\[1\] is 0"):
        sidt.plants.linear(3, a=1.0, b=[1.0, 0.0, 2.0])


def test_available_scenarios():
    assert {"paper-convex", "paper-nonconvex"} <= set(sidt.scenarios.available())


def test_networkx_weights_and_node_order():
    G = nx.Graph()
    G.add_nodes_from(["c", "a", "b"])
    G.add_edge("c", "a", weight=2.0)
    G.add_edge("a", "b", weight=0.5)
    net = sidt.Network.from_networkx(G)
    np.testing.assert_array_equal(net.adjacency().toarray(),
                                  [[0, 2.0, 0], [2.0, 0, 0.5], [0, 0.5, 0]])
    net_c = sidt.Network.from_networkx(G, weight="capacity")  # missing attribute: weight 1
    np.testing.assert_array_equal(net_c.laplacian().toarray(), [[1, -1, 0], [-1, 2, -1], [0, -1, 1]])


def test_from_edges_weights_argument_and_duplicates():
    net = sidt.Network.from_edges(3, [(0, 1), (1, 2), (2, 1)], weights=[1.5, 2.0, 0.5])
    np.testing.assert_array_equal(net.adjacency().toarray(), [[0, 1.5, 0], [1.5, 0, 2.5], [0, 2.5, 0]])
    with pytest.raises(ConfigError, match="weights has 1 entries but edges has 2"):
        sidt.Network.from_edges(3, [(0, 1), (1, 2)], weights=[1.0])


def test_copies_with_the_same_costs_share_one_optimum(monkeypatch):
    """with_ copies without new costs compute the optimum at most once between them (and
    their base), whether or not the base has computed it yet; new costs get their own."""
    import sidt.analysis.optimum as problem_mod  # (Problem.optimum calls it from there)

    calls = []
    real = problem_mod.find_optimum

    def counting(costs, **kw):
        calls.append(costs)
        return real(costs, **kw)

    monkeypatch.setattr(problem_mod, "find_optimum", counting)
    base = sidt.scenarios.load("paper-convex")
    kids = [base.with_(history=np.full(5, float(b))) for b in range(5)]
    grandkid = kids[0].with_(delay=0.01)
    assert {k.optimum.x_star.tobytes() for k in [*kids, grandkid, base]} == {
        base.optimum.x_star.tobytes()}
    assert len(calls) == 1
    other = base.with_(costs=sidt.costs.quadratic_scalar(5, 1.0, 2.0))
    assert other.optimum.x_star[0] == pytest.approx(-1.0)
    assert len(calls) == 2
