"""Fill-zone capacity, truck haul rates per block and face material hold in the plan."""

from __future__ import annotations

from collections import defaultdict

from benchmarks.generated_site import generated_site
from tests.scheduling.problems import tiny_instance
from worksite_engine.scheduling.allocation import Allocation, allocate
from worksite_engine.scheduling.instance import PlanInstance


def dumped(instance: PlanInstance, allocation: Allocation) -> tuple[dict, dict, dict]:
    by_id = {c.candidate_id: c for c in instance.candidates}
    bank_to = defaultdict(float)
    tonnes_to = defaultdict(float)
    bank_from = defaultdict(float)
    for (_, cid, b), k in allocation.cycle_counts.items():
        c = by_id[cid]
        bank_to[c.dump_id] += k * c.bank_m3_per_cycle
        tonnes_to[c.dump_id, b] += k * c.payload_kg / 1000.0
        bank_from[c.face_id] += k * c.bank_m3_per_cycle
    return bank_to, tonnes_to, bank_from


def test_fill_zone_takes_no_more_than_its_capacity() -> None:
    instance = tiny_instance(goal_t=38.0, dump_kind="fill", fill_capacity_m3=20.0)
    allocation = allocate(instance)
    assert allocation.ok, allocation.message
    bank_to, _, _ = dumped(instance, allocation)
    assert 19.0 <= bank_to["D1"] <= 20.0 + 1e-9


def test_truck_stand_gets_no_more_than_its_trucks_haul_per_block() -> None:
    instance = tiny_instance(goal_t=38.0, haul_rate_t_per_h=40.0)
    allocation = allocate(instance)
    assert allocation.ok, allocation.message
    _, tonnes_to, _ = dumped(instance, allocation)
    assert all(t <= 40.0 * 0.5 + 1e-9 for t in tonnes_to.values())
    assert any(b.kind == "truck_haul" for b in allocation.binding)


def test_generated_site_respects_every_capacity() -> None:
    instance = generated_site(shift_h=3.0, goal_share=0.5)  # 80 % of a 3 h shift takes HiGHS ~9 s to 1 %
    allocation = allocate(instance)
    assert allocation.ok, allocation.message
    bank_to, tonnes_to, bank_from = dumped(instance, allocation)
    for dump in instance.dumps:
        if dump.kind == "fill":
            assert dump.capacity_bank_m3 is not None and bank_to[dump.dump_id] <= dump.capacity_bank_m3 + 1e-6
        else:
            assert dump.haul_rate_t_per_h is not None
            for b in range(instance.constraints.block_count):
                hours = instance.constraints.block_hours(b)
                assert tonnes_to[dump.dump_id, b] <= dump.haul_rate_t_per_h * hours + 1e-6
    for face in instance.faces:
        assert bank_from[face.face_id] <= face.bank_volume_m3 + 1e-6
    assert allocation.production_t is not None
    for goal in instance.goals:
        assert allocation.production_t[goal.goal_id] >= goal.tonnes - 1e-6
    assert allocation.mip_gap is not None and allocation.mip_gap <= 0.01
    assert allocation.co2_kg is not None and allocation.fuel_l is not None
    assert abs(allocation.co2_kg / allocation.fuel_l - 2.68) < 1e-9
