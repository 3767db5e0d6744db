"""The generated ctypes structures have the layout the Rust side reports."""

import ctypes
import unittest

from minmax_mpc_plant import contract as c


class LayoutTest(unittest.TestCase):
    def test_ctypes_agrees_with_rust_on_every_payload(self):
        for name, rust in c.LAYOUT.items():
            cls = getattr(c, name)
            with self.subTest(payload=name):
                self.assertEqual(ctypes.sizeof(cls), rust["size"])
                self.assertEqual(ctypes.alignment(cls), rust["align"])
                offsets = {f: getattr(cls, f).offset for f, _ in cls._fields_}
                self.assertEqual(offsets, rust["offsets"])

    def test_documented_sizes_and_type_names(self):
        # docs/plant-contract.md states these; a layout change must bump .vN.
        expected = {
            "StateSample": (96, "mmpc.StateSample.v1"),
            "Command": (72, "mmpc.Command.v1"),
            "Event": (256, "mmpc.Event.v1"),
            "ScenarioAnnouncement": (264, "mmpc.Scenario.v1"),
            "PlantReport": (168, "mmpc.PlantReport.v1"),
        }
        for name, (size, type_name) in expected.items():
            cls = getattr(c, name)
            self.assertEqual((ctypes.sizeof(cls), cls.type_name()), (size, type_name), name)
        self.assertEqual(c.StateSample.flags.offset, 84)
        self.assertEqual(c.Command.status.offset, 44)

    def test_names_and_flags(self):
        self.assertEqual(c.service_names("r1")["command"], "mmpc/r1/controller/command")
        self.assertEqual(c.node_name("r1", "plant"), "mmpc/r1/plant")
        self.assertEqual(int(c.StateFlags.IN_TARGET | c.StateFlags.FINAL), 5)
        self.assertEqual(c.QOS["state"].history, 1)
        self.assertEqual(c.QOS["command"].history, 0)
        self.assertIn(c.EventCode.HANDSHAKE_MISMATCH, c.REFUSAL_CODES)
        self.assertNotIn(c.EventCode.X0_DIFFERS, c.REFUSAL_CODES)


if __name__ == "__main__":
    unittest.main()
