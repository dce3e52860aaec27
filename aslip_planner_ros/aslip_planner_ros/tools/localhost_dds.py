"""Keep every DDS packet on loopback: a Fast DDS profile that allows only 127.0.0.1.

The profile turns the builtin transports off, uses one UDPv4 transport
whitelisted to 127.0.0.1, and lists explicit unicast initial peers on
127.0.0.1 for the first participants of the domain (explicit ports, because
the default peer range covers only four participants). The ports follow the
RTPS well-known port formula for the domain, so the file is written per
domain. Import-free of rclpy: set the environment *before* rclpy starts.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

PEERS = 24  # participants on this host that can find each other
PB, DG, PG, D1 = 7400, 250, 2, 10  # RTPS port parameters (spec defaults)


D3 = 11  # offset of the user-traffic unicast port


def discovery_port(domain: int, participant: int) -> int:
    return PB + DG * domain + D1 + PG * participant


def max_domain(peers: int = PEERS) -> int:
    """The largest ROS_DOMAIN_ID whose ports (user unicast of the last peer
    included) stay below 65536: 232 for 24 peers. Linux's ephemeral port range
    (32768-60999) overlaps the ports of domains 102-214, which ROS therefore
    advises against; they work unless another socket holds the port."""
    return (65535 - PB - D3 - PG * (peers - 1)) // DG


def profile_xml(domain: int, peers: int = PEERS) -> str:
    locators = "\n".join(
        f"            <locator><udpv4><address>127.0.0.1</address>"
        f"<port>{discovery_port(domain, i)}</port></udpv4></locator>"
        for i in range(peers)
    )
    return f"""<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>loopback_udp</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="aslip_loopback_only" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports><transport_id>loopback_udp</transport_id></userTransports>
        <defaultUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </defaultUnicastLocatorList>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
{locators}
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
"""


def loopback_env(domain: int, folder: str | os.PathLike | None = None) -> dict:
    """Environment variables that confine DDS to loopback on this domain."""
    if not 0 <= domain <= max_domain():
        raise ValueError(
            f"ROS_DOMAIN_ID must be in [0, {max_domain()}] for valid UDP ports, got {domain}"
        )
    folder = Path(folder or tempfile.gettempdir())
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"aslip_fastdds_loopback_domain{domain}.xml"
    path.write_text(profile_xml(domain))
    return {
        "RMW_IMPLEMENTATION": "rmw_fastrtps_cpp",
        "FASTDDS_DEFAULT_PROFILES_FILE": str(path),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        "ROS_DOMAIN_ID": str(domain),
    }


def apply_loopback_env(domain: int | None = None) -> dict:
    """Set the loopback environment in this process (before rclpy.init)."""
    if domain is None:
        domain = int(os.environ.get("ROS_DOMAIN_ID", "0"))
    env = loopback_env(domain)
    os.environ.update(env)
    return env
