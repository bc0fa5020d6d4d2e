"""A small exact-or-slop stamp synchronizer (what message_filters' ApproximateTime does for two streams).

Pure Python, no ROS: the node feeds it (stamp in integer nanoseconds, payload) for images and detection arrays
and gets back pairs in stamp order. A detection array pairs with the image of the same stamp, or the nearest
one within ``slop_ns``. Buffers are bounded; a message that can no longer be paired — older than the newest
paired stamp, or older than the newest stamp seen on the other stream by more than the slop — is dropped and
counted. Frames are released strictly in increasing stamp order. Without an image stream
(:meth:`StampSynchronizer.add_alone`) each detection array is a frame of its own, in the same order.
"""
from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Generic, TypeVar

A = TypeVar("A")
B = TypeVar("B")


@dataclass
class SyncCounters:
    """How many messages were paired, dropped unpaired (per stream), or arrived too late to be used."""

    paired: int = 0
    unpaired_images: int = 0
    unpaired_detections: int = 0
    late: int = 0
    overflow: int = 0


@dataclass
class _Buffer(Generic[A]):
    capacity: int
    items: OrderedDict[int, A] = field(default_factory=OrderedDict)

    def add(self, stamp: int, item: A) -> bool:
        """Insert; returns False when the buffer was full and its oldest entry was dropped."""
        self.items[stamp] = item
        self.items.move_to_end(stamp)
        if len(self.items) > self.capacity:
            self.items.popitem(last=False)
            return False
        return True

    def nearest(self, stamp: int, slop: int) -> int | None:
        best, best_d = None, slop + 1
        for s in self.items:
            d = abs(s - stamp)
            if d < best_d:
                best, best_d = s, d
        return best


class StampSynchronizer(Generic[A, B]):
    """Pairs images (A) and detection arrays (B) by header stamp (ns); see the module docstring."""

    def __init__(self, slop_ns: int, capacity: int = 30) -> None:
        if slop_ns < 0 or capacity < 1:
            raise ValueError("slop_ns must be >= 0 and capacity >= 1")
        self.slop_ns = slop_ns
        self.counters = SyncCounters()
        self._images: _Buffer[A] = _Buffer(capacity)
        self._dets: _Buffer[B] = _Buffer(capacity)
        self._last_released: int | None = None

    def reset(self) -> None:
        """Forget buffered messages and the release order (after time went backwards); counters are kept."""
        self._images.items.clear()
        self._dets.items.clear()
        self._last_released = None

    def add_image(self, stamp_ns: int, image: A) -> list[tuple[int, A, B]]:
        """Offer an image; returns the pairs that became complete, oldest first."""
        if self._is_late(stamp_ns):
            return []
        if not self._images.add(stamp_ns, image):
            self.counters.overflow += 1
        return self._match()

    def add_detections(self, stamp_ns: int, dets: B) -> list[tuple[int, A, B]]:
        """Offer a detection array; returns the pairs that became complete, oldest first."""
        if self._is_late(stamp_ns):
            return []
        if not self._dets.add(stamp_ns, dets):
            self.counters.overflow += 1
        return self._match()

    def add_alone(self, stamp_ns: int, dets: B) -> list[tuple[int, None, B]]:
        """With no image stream: a detection array is a frame by itself, released at once (counted as paired)
        unless it is late (not newer than the last frame released)."""
        if self._is_late(stamp_ns):
            return []
        self._last_released = stamp_ns
        self.counters.paired += 1
        return [(stamp_ns, None, dets)]

    def _is_late(self, stamp_ns: int) -> bool:
        if self._last_released is not None and stamp_ns <= self._last_released:
            self.counters.late += 1
            return True
        return False

    def _match(self) -> list[tuple[int, A, B]]:
        out: list[tuple[int, A, B]] = []
        for d_stamp in sorted(self._dets.items):
            i_stamp = self._images.nearest(d_stamp, self.slop_ns)
            if i_stamp is None:
                continue
            image = self._images.items.pop(i_stamp)
            dets = self._dets.items.pop(d_stamp)
            # everything older than this pair can no longer be released in order
            self._drop_older(i_stamp, d_stamp)
            self._last_released = max(i_stamp, d_stamp)
            self.counters.paired += 1
            out.append((i_stamp, image, dets))
        self._expire()
        return out

    def _drop_older(self, i_stamp: int, d_stamp: int) -> None:
        for s in [s for s in self._images.items if s < i_stamp]:
            del self._images.items[s]
            self.counters.unpaired_images += 1
        for s in [s for s in self._dets.items if s < d_stamp]:
            del self._dets.items[s]
            self.counters.unpaired_detections += 1

    def _expire(self) -> None:
        """Drop messages whose partner can no longer arrive: older than the other stream's newest - slop."""
        if self._dets.items:
            newest_det = max(self._dets.items)
            for s in [s for s in self._images.items if s < newest_det - self.slop_ns]:
                del self._images.items[s]
                self.counters.unpaired_images += 1
        if self._images.items:
            newest_img = max(self._images.items)
            for s in [s for s in self._dets.items if s < newest_img - self.slop_ns]:
                del self._dets.items[s]
                self.counters.unpaired_detections += 1
