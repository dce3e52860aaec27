"""A rosbag2 directory that survives a killed recorder (no rclpy here).

The bag is written as a sequence of complete MCAP files ("segments"): each
segment is written by its own `rosbags` Writer in a hidden folder, and when it
is rotated (every `segment_s` of wall time, and at close) it is closed (chunks,
summary and footer written), moved into the bag directory, and metadata.yaml
is rewritten to list every finished segment (written to a temporary file and
renamed: never torn). A SIGKILL therefore loses only the open segment, at most
`segment_s` of messages; everything before it opens in `rosbags`, `ros2 bag`
and MCAP tools. The open segment's folder (`.writing/`) is left behind and
ignored by readers.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import yaml
from rosbags.rosbag2 import StoragePlugin, Writer

WRITING = ".writing"


class SegmentedBag:
    def __init__(self, path: Path, topics: list, typestore, ros_distro: str):
        """topics: (name, type name, rosbags Qos) per topic."""
        self.path = Path(path)
        if self.path.exists():
            raise FileExistsError(f"{self.path} exists; choose a new bag path")
        self.path.mkdir(parents=True)
        self._topics, self._store, self._distro = topics, typestore, ros_distro
        self._meta = None  # the merged metadata of the finished segments
        self._index = 0
        self.counts = {name: 0 for name, _, _ in topics}
        self._open()

    def _open(self) -> None:
        self._segment = self.path / WRITING / f"{self.path.name}_{self._index}"
        self._segment.parent.mkdir(exist_ok=True)
        self._writer = Writer(self._segment, version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.set_custom_data("ros_distro", self._distro)
        self._writer.open()
        self._conns = {}
        for name, type_name, qos in self._topics:
            self._conns[name] = self._writer.add_connection(
                name, type_name, typestore=self._store, offered_qos_profiles=[qos]
            )
        self._written = 0

    def write(self, topic: str, stamp_ns: int, data: bytes) -> None:
        self._writer.write(self._conns[topic], stamp_ns, data)
        self._written += 1
        self.counts[topic] += 1

    def rotate(self) -> None:
        """Finish the open segment (if it holds anything) and start the next."""
        if self._written == 0:
            return
        self._finish()
        self._index += 1
        self._open()

    def close(self) -> None:
        if self._written:
            self._finish()
        else:
            self._writer.close()
            shutil.rmtree(self._segment)
        shutil.rmtree(self.path / WRITING, ignore_errors=True)
        if self._meta is None:  # nothing recorded: an empty but valid bag
            self._meta = {"rosbag2_bagfile_information": _empty_info(self._distro)}
            self._write_metadata()

    def _finish(self) -> None:
        self._writer.close()
        info = yaml.safe_load((self._segment / "metadata.yaml").read_text())
        info = info["rosbag2_bagfile_information"]
        for name in info["relative_file_paths"]:
            (self._segment / name).replace(self.path / name)
        shutil.rmtree(self._segment)
        self._merge(info)
        self._write_metadata()

    def _merge(self, seg: dict) -> None:
        seg["ros_distro"] = self._distro
        if self._meta is None:
            self._meta = {"rosbag2_bagfile_information": seg}
            return
        info = self._meta["rosbag2_bagfile_information"]
        end = max(_end(info), _end(seg))
        info["starting_time"]["nanoseconds_since_epoch"] = min(_start(info), _start(seg))
        info["duration"]["nanoseconds"] = end - _start(info)
        info["message_count"] += seg["message_count"]
        info["relative_file_paths"] += seg["relative_file_paths"]
        info["files"] += seg["files"]
        counts = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
        for topic in seg["topics_with_message_count"]:
            name = topic["topic_metadata"]["name"]
            if name in counts:
                counts[name]["message_count"] += topic["message_count"]
            else:
                info["topics_with_message_count"].append(topic)

    def _write_metadata(self) -> None:
        tmp = self.path / "metadata.yaml.tmp"
        tmp.write_text(yaml.safe_dump(self._meta, sort_keys=False))
        tmp.replace(self.path / "metadata.yaml")


def _start(info: dict) -> int:
    return info["starting_time"]["nanoseconds_since_epoch"]


def _end(info: dict) -> int:
    return _start(info) + info["duration"]["nanoseconds"]


def _empty_info(distro: str) -> dict:
    return {
        "version": 9,
        "storage_identifier": "mcap",
        "relative_file_paths": [],
        "duration": {"nanoseconds": 0},
        "starting_time": {"nanoseconds_since_epoch": 0},
        "message_count": 0,
        "topics_with_message_count": [],
        "compression_format": "",
        "compression_mode": "",
        "files": [],
        "custom_data": {"ros_distro": distro},
        "ros_distro": distro,
    }
