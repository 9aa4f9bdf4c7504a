"""The API's response bodies, one module per route family: every key a route answers is a
declared field, and a key a route would answer without declaring it is an error (`Body`), never
dropped or passed through unchecked; tests/server/test_openapi_contract.py holds them to it."""
