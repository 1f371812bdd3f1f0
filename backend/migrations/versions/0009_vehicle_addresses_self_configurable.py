"""Vehicle CAN addresses move out of J1939's preassigned range (issue 26): 1-127 become 0x81-0xF7.

J1939 preassigns addresses 0-127 (engine 0, transmission 3, ...); a vehicle there could take an
engine's address on a shared bus. Vehicles now sit in the self-configurable range with the gateway:
vehicle n (1-119) becomes 0x80 + n (5 -> 0x85), so the old number still reads in the new one, and
120-127, which would land on 248-255 (preassigned and global), take the lowest free address of their
site's 0x81-0xF7. A plan queued or being sent was made for the old address (its setpoints' checksums
cover it), so it fails with the reason and is asked for again. Each vehicle is restarted with its
new ``--vehicle-id`` (docs/can-bridge.md).

Revision ID: 0009
Revises: 0008
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0009"
down_revision = "0008"
branch_labels = None
depends_on = None

FIRST, LAST = 0x81, 0xF7  # worksite_engine.bridge.address_claim.VEHICLE_ADDRESSES, stated here as of this revision
OFFSET = 0x80


def upgrade() -> None:
    bind = op.get_bind()
    rows = bind.execute(sa.text("SELECT id, site_id, can_address FROM vehicles ORDER BY site_id, id")).all()
    by_site: dict[int, set[int]] = {}
    for _id, site_id, address in rows:
        by_site.setdefault(site_id, set()).add(address + OFFSET if 1 <= address <= LAST - OFFSET else address)
    moved: dict[int, tuple[int, int]] = {}
    for vehicle_id, site_id, address in rows:
        if FIRST <= address <= LAST:
            continue
        taken = by_site[site_id]
        new = address + OFFSET if 1 <= address <= LAST - OFFSET else min(set(range(FIRST, LAST + 1)) - taken)
        taken.add(new)
        moved[vehicle_id] = (address, new)
    # Two passes through numbers no vehicle has, so the per-site unique constraint holds at every step.
    for vehicle_id, (_old, new) in moved.items():
        bind.execute(sa.text("UPDATE vehicles SET can_address = :a WHERE id = :i"), {"a": -new, "i": vehicle_id})
    for vehicle_id, (old, new) in moved.items():
        bind.execute(sa.text("UPDATE vehicles SET can_address = :a WHERE id = :i"), {"a": new, "i": vehicle_id})
        reason = (
            f"the vehicle's CAN address moved from 0x{old:02X} to 0x{new:02X} (out of J1939's preassigned 1-127, "
            "migration 0009) before this plan was sent: ask for the delivery again"
        )
        bind.execute(
            sa.text(
                "UPDATE deliveries SET status = 'failed', reason = :r "
                "WHERE vehicle_id = :i AND status IN ('queued', 'sending')"
            ),
            {"r": reason, "i": vehicle_id},
        )


def downgrade() -> None:
    bind = op.get_bind()
    bind.execute(sa.text("UPDATE vehicles SET can_address = -(can_address - :o) WHERE can_address > :o"), {"o": OFFSET})
    bind.execute(sa.text("UPDATE vehicles SET can_address = -can_address WHERE can_address < 0"))
