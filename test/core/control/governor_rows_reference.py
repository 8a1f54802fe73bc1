"""The governor's constraint rows as the session built them in Python before constraint_rows.py
(one ``ContactMonitor.pair_contact`` / ``body_contact``, one ``_may_bind`` with numpy and one
``ConstraintTable.refresh`` / ``keep`` per row): the reference the compiled rows are checked
against (test_governor_rows.py) and timed against (benchmarks/bench_governor_rows.py)."""

import numpy as np

from lwa4_posture_control.errors import InvalidInput
from lwa4_posture_control.core.control.session import OTHER_BODIES_PER_CYCLE, ControlSession
from lwa4_posture_control.core.safety.governor import C_PARTNER, ConstraintTable, acting_distance


class PythonRowsSession(ControlSession):
    """``ControlSession`` with the governor's rows built row by row in Python."""

    def _governor_constraints(self, state, contact) -> ConstraintTable:
        bodies = len(self._cycle_points) if self._cycle_points is not None else 1
        table = self._constraint_table
        if table is None or table.rows.shape[0] != 3 + 2 * bodies:
            table = self._constraint_table = ConstraintTable(self.model.n, 3 + 2 * bodies)
            table.rows[3 + bodies:, C_PARTNER] = 4 + np.arange(bodies)
            self._body_constraints = {}
        table.refresh(0, contact)
        self._python_other_bodies(state, contact, table, bodies)
        monitor, cache = self.contact_monitor, self._neighbour_constraints
        self._governor_cycle += 1
        for side, link in enumerate(self._neighbour_links(contact)):   # next closest links
            row = 1 + side
            if not 0 <= link < len(monitor.link_names):
                table.keep(row, False)
                continue
            key = (link, contact.body_index)
            cached = cache.get(side)
            if (cached is None or cached[0] != key or cached[1] < self._governor_cycle - 1
                    or (self._governor_cycle + side) % 2 == 0):
                try:
                    other = monitor.pair_contact(state, link, contact.body_index)
                except InvalidInput:     # a link without collision pairs
                    cache[side] = (key, self._governor_cycle, False)
                    table.keep(row, False)
                    continue
                cache[side] = (key, self._governor_cycle, self._python_refresh(table, row, other, state))
            else:
                table.keep(row, cached[2])
        return table

    def _may_bind(self, contact, state) -> bool:
        pfl_distance = self.governor.settings.pfl_distance
        if contact.distance <= pfl_distance:
            return True
        speeds = np.maximum(self.model.limits.velocity, np.abs(state.qd))
        fastest = float(np.abs(contact.direction @ contact.jacobian) @ speeds)
        return contact.distance <= acting_distance(pfl_distance, fastest, 0.0, self._margin_time)

    def _python_refresh(self, table, row, contact, state) -> bool:
        within = self._may_bind(contact, state)
        if within:
            table.refresh(row, contact)
        else:
            table.keep(row, False)
        return within

    def _python_other_bodies(self, state, contact, table, bodies) -> None:
        monitor, cache, cycle = self.contact_monitor, self._body_constraints, self._governor_cycle
        stride = max(1, -(-(bodies - 1) // OTHER_BODIES_PER_CYCLE))
        for body in range(bodies):
            row = 3 + body
            if body == contact.body_index:
                table.keep(row, False)
                table.keep(row + bodies, False)
                cache.pop(body, None)
                cache.pop(bodies + body, None)
                continue
            cached, second = cache.get(body), cache.get(bodies + body)
            if cached is None or cached[0] <= cycle - stride or (cycle + body) % stride == 0:
                closest = monitor.body_contact(state, body)
                cache[body] = (cycle, self._python_refresh(table, row, closest, state))
                links = monitor.next_closest_links(body, closest.link_index, 1)
                try:                      # the next closest link's pair (session._second_link)
                    other = monitor.pair_contact(state, links[0], body)
                except (IndexError, InvalidInput):
                    cache[bodies + body] = (cycle, False)
                    table.keep(row + bodies, False)
                    continue
                cache[bodies + body] = (cycle, self._python_refresh(table, row + bodies, other, state))
            else:
                table.keep(row, cached[1])
                table.keep(row + bodies, second is not None and second[1])
