"""A logging filter that keeps secrets out of every log line: the `token` query parameter
(uvicorn logs request lines and websocket handshakes with their query) and the token itself."""

from __future__ import annotations

import logging
import re

REDACTED = "[redacted]"
TOKEN_IN_QUERY = re.compile(r"([?&]token=)[^&\s\"']*", re.IGNORECASE)
REQUEST_LOGGERS = ("uvicorn.access", "uvicorn.error", "uvicorn")


class RedactSecrets(logging.Filter):
    """Rewrites a record's message and string arguments with the secrets replaced."""

    def __init__(self, secrets: tuple[str, ...] = ()) -> None:
        super().__init__()
        self.secrets = tuple(s for s in secrets if s)

    def redact(self, text: str) -> str:
        text = TOKEN_IN_QUERY.sub(rf"\g<1>{REDACTED}", text)
        for secret in self.secrets:
            text = text.replace(secret, REDACTED)
        return text

    def filter(self, record: logging.LogRecord) -> bool:
        if isinstance(record.msg, str):
            record.msg = self.redact(record.msg)
        if isinstance(record.args, tuple):
            record.args = tuple(self.redact(a) if isinstance(a, str) else a for a in record.args)
        elif isinstance(record.args, dict):
            record.args = {
                k: self.redact(v) if isinstance(v, str) else v for k, v in record.args.items()
            }
        return True


def install_redaction(secrets: tuple[str, ...] = ()) -> RedactSecrets:
    """Add one RedactSecrets to uvicorn's request loggers and to every handler of them and of
    the root logger (so records of any logger that reach a handler are redacted too); a
    previous one is replaced, so calling it again only updates the secrets."""
    redaction = RedactSecrets(secrets)
    targets: list[logging.Filterer] = []
    for name in REQUEST_LOGGERS:
        logger = logging.getLogger(name)
        targets += [logger, *logger.handlers]
    targets += logging.getLogger().handlers
    for target in targets:
        for old in [f for f in target.filters if isinstance(f, RedactSecrets)]:
            target.removeFilter(old)
        target.addFilter(redaction)
    return redaction


__all__ = ["REDACTED", "RedactSecrets", "install_redaction"]
