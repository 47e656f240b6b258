"""Optional TLS: with a certificate and key in [server], ankled serves HTTPS and WSS only;
a half-configured or unreadable TLS setup is refused at start with the key or file named."""
import json
import shutil
import socket
import ssl
import subprocess

import pytest
import requests
import websocket

from conftest import ANKLED, Server


@pytest.fixture(scope="module")
def cert(tmp_path_factory):
    d = tmp_path_factory.mktemp("tls")
    key, crt = d / "key.pem", d / "cert.pem"
    r = subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "2",
                        "-subj", "/CN=127.0.0.1", "-addext", "subjectAltName=IP:127.0.0.1",
                        "-keyout", str(key), "-out", str(crt)], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stderr
    return crt, key


def write_config(tmp_path, cert_file, key_file):
    cfg = tmp_path / "tls.toml"
    cfg.write_text(f'[server]\ntls_cert_file = "{cert_file}"\ntls_key_file = "{key_file}"\n')
    return cfg


@pytest.fixture
def tls_server(tmp_path, cert):
    crt, key = cert
    s = Server(data_dir=str(tmp_path), scheme="https", verify=str(crt),
               extra=["--config", str(write_config(tmp_path, crt, key))])
    s.add_users()
    s.start()
    yield s
    s.stop()
    shutil.rmtree(s.data_dir, ignore_errors=True)


def test_https_serves_the_api_and_plain_http_gets_nothing(tls_server):
    therapist = tls_server.login("therapist")
    assert therapist.device()["mode"] == "simulated"
    with pytest.raises(requests.exceptions.SSLError):
        requests.get(tls_server.base + "/health", timeout=5, verify=True)  # untrusted CA
    # A plain HTTP request on the TLS port is not answered as HTTP.
    with socket.create_connection(("127.0.0.1", tls_server.port), timeout=5) as sock:
        sock.sendall(b"GET /api/v1/health HTTP/1.1\r\nHost: x\r\n\r\n")
        try:
            reply = sock.recv(4096)
        except (ConnectionResetError, socket.timeout):
            reply = b""
        assert not reply.startswith(b"HTTP/1.1 200")


def test_wss_telemetry_flows_over_tls(tls_server, cert):
    observer = tls_server.login("observer")
    ticket = observer.post("/auth/ws-ticket").json()["ticket"]
    ws = websocket.create_connection(f"wss://127.0.0.1:{tls_server.port}/api/v1/ws?ticket={ticket}",
                                     timeout=10, sslopt={"ca_certs": str(cert[0]),
                                                         "cert_reqs": ssl.CERT_REQUIRED})
    try:
        ws.send(json.dumps({"jsonrpc": "2.0", "id": 1, "method": "subscribe",
                            "params": {"topics": ["telemetry"], "rate_hz": 20}}))
        methods = set()
        for _ in range(20):
            msg = json.loads(ws.recv())
            methods.add(msg.get("method") or ("result" if "result" in msg else "?"))
            if "telemetry" in methods:
                break
        assert "telemetry" in methods, methods
    finally:
        ws.close()


def handshake(port, version):
    """Whether a TLS handshake pinned to `version` succeeds (any certificate accepted)."""
    ctx = ssl.SSLContext(ssl.PROTOCOL_TLS_CLIENT)
    ctx.check_hostname = False
    ctx.verify_mode = ssl.CERT_NONE
    ctx.minimum_version = ctx.maximum_version = version
    ctx.set_ciphers("ALL:@SECLEVEL=0")  # so that the client side could speak old versions
    with socket.create_connection(("127.0.0.1", port), timeout=5) as sock:
        try:
            ctx.wrap_socket(sock).close()
            return True
        except ssl.SSLError:
            return False


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_only_tls_1_2_and_newer_are_accepted(tls_server):
    assert handshake(tls_server.port, ssl.TLSVersion.TLSv1_2)
    assert handshake(tls_server.port, ssl.TLSVersion.TLSv1_3)
    assert not handshake(tls_server.port, ssl.TLSVersion.TLSv1_1)
    assert not handshake(tls_server.port, ssl.TLSVersion.TLSv1)


def test_bad_tls_settings_are_refused_at_start(tmp_path, cert):
    crt, key = cert
    cases = [
        (f'[server]\ntls_cert_file = "{crt}"\n', "server.tls_key_file"),
        (f'[server]\ntls_cert_file = "{crt}"\ntls_key_file = "{tmp_path}/missing.pem"\n',
         "missing.pem"),
        (f'[server]\ntls_cert_file = "{key}"\ntls_key_file = "{key}"\n', "TLS certificate"),
    ]
    for text, named in cases:
        cfg = tmp_path / "bad.toml"
        cfg.write_text(text)
        r = subprocess.run([ANKLED, "--config", str(cfg), "--data-dir", str(tmp_path), "--listen",
                            "127.0.0.1:0"], capture_output=True, text=True, timeout=30)
        assert r.returncode != 0, text
        assert named in r.stderr, (text, r.stderr)
