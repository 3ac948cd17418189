from dmfb.model import DropletRoute, Net, Problem, Rect, Subproblem


def test_droplets_of_three_pin_net_share_sink():
    net = Net("m", sources=((0, 0), (4, 0)), sink=(2, 3))
    sub = Subproblem(1, (Rect(1, 1, 1, 1),), (net,))
    drops = sub.droplets()
    assert [d.source for d in drops] == [(0, 0), (4, 0)]
    assert {d.sink for d in drops} == {(2, 3)}
    assert net.is_three_pin and sub.is_blocked((1, 1)) and not sub.is_blocked((2, 1))


def test_route_parks_at_sink():
    r = DropletRoute("n", (0, 0), (2, 0), [(0, 0), (1, 0), (2, 0)])
    assert r.arrival == 2 and r.at(10) == (2, 0)
    p = Problem("p", 3, 3, (Subproblem(1, (), ()),), timing_constraint=20)
    assert p.deadline(p.subproblems[0]) == 20 and not p.in_array((3, 0))
