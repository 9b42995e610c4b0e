"""The certificate files of a client of a TLS scheduler (`[cluster] security = {ca_file,
cert, key}`), read and checked before any connection.

Each file goes through the one bounded reader (`swarm.outputs.io.read_bounded`): a regular
file of at most MAX_PEM_BYTES; a FIFO, device, socket or folder, and a name with a NUL
character, are refused at once. Then each is checked as what its key says, with the TLS
library itself: ca_file and cert hold PEM certificates, key is the unencrypted private key
of cert. A file that is empty, garbage, truncated or the key of another certificate is one
line naming its key and its file (never the TLS library's bare "[SSL] PEM lib"). The
client is then given the contents read here, so what was checked is what is used."""

from __future__ import annotations

import os
import ssl
import tempfile

from ..outputs.io import read_bounded

SECURITY_KEYS = ("ca_file", "cert", "key")
MAX_PEM_BYTES = 1 << 20  # per file; a PEM bundle of every public CA is about 0.2 MiB


def read_security(files, error, path: str = "cluster.security") -> tuple[str, str, str]:
    """(ca, cert, key) PEM texts of the files named by `files` (ca_file, cert, key), or
    `error` (an exception class) with one line naming the key and the file at fault."""
    texts = []
    for key, f in zip(SECURITY_KEYS, files):
        where = f"{path}.{key}"
        data = read_bounded(f, MAX_PEM_BYTES, "PEM file", lambda m, where=where: error(f"{where}: {m}"),
                            streams=False)
        try:
            text = data.decode("ascii")
        except UnicodeDecodeError:
            raise error(f"{where}: {f}: not a PEM file (it is not text)") from None
        if not text.strip():
            raise error(f"{where}: {f}: is empty; give a PEM file")
        texts.append(text)
    ca, cert, key = texts
    for name, f, text in (("ca_file", files[0], ca), ("cert", files[1], cert)):
        why = _certificate_problem(text)
        if why:
            raise error(f"{path}.{name}: {f}: {why}")
    why = _chain_problem(cert, key)
    if why:
        raise error(f"{path}.key: {files[2]}: {why} (cluster.security.cert: {files[1]})")
    return ca, cert, key


def _certificate_problem(text: str) -> str | None:
    """Why `text` holds no PEM certificate the TLS library can read; None when it does."""
    ctx = ssl.SSLContext(ssl.PROTOCOL_TLS_CLIENT)
    try:
        ctx.load_verify_locations(cadata=text)
    except (ssl.SSLError, ValueError):
        return "holds no readable PEM certificate (-----BEGIN CERTIFICATE----- ... -----END CERTIFICATE-----)"
    return None


def _chain_problem(cert: str, key: str) -> str | None:
    """Why `key` is not a usable private key of `cert`; None when it is."""
    if "ENCRYPTED" in key.split("-----END", 1)[0]:
        return "the private key is encrypted with a password; give an unencrypted key file"
    ctx = ssl.SSLContext(ssl.PROTOCOL_TLS_CLIENT)
    with tempfile.TemporaryDirectory(prefix="swarm-tls-") as tmp:  # mode 0700: private to this user
        paths = []
        for name, text in (("cert.pem", cert), ("key.pem", key)):
            p = os.path.join(tmp, name)
            fd = os.open(p, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
            with os.fdopen(fd, "w") as fh:
                fh.write(text)
            paths.append(p)
        try:
            ctx.load_cert_chain(*paths, password=lambda: b"")  # an encrypted key fails instead of prompting
        except ssl.SSLError as e:
            if getattr(e, "reason", None) == "KEY_VALUES_MISMATCH":
                return "not the private key of the certificate given as cert"
            return "holds no readable PEM private key (-----BEGIN PRIVATE KEY----- ... -----END PRIVATE KEY-----)"
    return None

